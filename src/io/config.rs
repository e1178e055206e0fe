//! The TOML configuration file: every parameter, planner and firmware, validated once at
//! start-up with messages naming the field. `crate::params::PARAMS` describes each one
//! (`adap-rpf --print-params`); `deploy/adap-rpf.toml` is the deployed file.

use crate::config::{duration, within, ConfigError, Problem};
use crate::control::firmware::FirmwareParams;
use crate::control::schedule::TimingConfig;
use crate::drive::DriveConfig;
use crate::params::{Range, PARAMS};
use crate::types::Millis;
use crate::watchdog::WatchdogConfig;
use crate::wire::auth::{AllowList, MAX_SOURCES};
use crate::wire::RxConfig;
use crate::PlannerConfig;
use serde::{Deserialize, Serialize};
use std::net::{IpAddr, SocketAddr};

/// `[wire]`: the track / map datagrams.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WireSection {
    /// UDP address to listen on.
    pub listen: String,
    /// Source IP addresses datagrams are accepted from (at most 8).
    pub allow: Vec<String>,
    /// File holding the pre-shared key as hex (16..64 bytes).
    pub key_file: String,
    /// Oldest accepted timestamp, behind our wall clock.
    pub max_age_ms: Millis,
    /// Furthest accepted timestamp, ahead of our wall clock.
    pub max_future_ms: Millis,
    /// Tracks with a lower confidence are ignored, [0, 1].
    pub min_confidence: f32,
    /// A local map older than this is not used.
    pub map_timeout_ms: Millis,
    /// Most datagrams read per I/O tick.
    pub max_datagrams_per_tick: u32,
    /// File keeping the high-water marks of accepted sequence numbers across restarts
    /// ("" = in memory only: a replay after a restart with the clock set back is accepted;
    /// the deployed configuration sets `/var/lib/adap-rpf/replay-marks`).
    pub replay_state_file: String,
    /// Most a sequence number may run ahead of the last accepted one beyond the µs its
    /// timestamp advanced.
    pub max_seq_jump: u64,
    /// The stored high-water mark is written this many numbers ahead (one file write per
    /// this many datagrams; after a crash at most this many are refused).
    pub mark_margin: u32,
}

impl Default for WireSection {
    fn default() -> Self {
        Self {
            listen: "0.0.0.0:47800".into(),
            allow: vec!["127.0.0.1".into()],
            key_file: "/etc/adap-rpf/key".into(),
            max_age_ms: Millis::new(250),
            max_future_ms: Millis::new(50),
            min_confidence: 0.0,
            map_timeout_ms: Millis::new(1000),
            max_datagrams_per_tick: 16,
            replay_state_file: String::new(),
            max_seq_jump: 1_000_000,
            mark_margin: 20,
        }
    }
}

/// `[can]`: the SocketCAN interface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CanSection {
    /// Interface name.
    pub iface: String,
    /// Reopen a missing or downed interface at most this often.
    pub reopen_ms: Millis,
    /// Most frames read per I/O tick.
    pub max_frames_per_tick: u32,
}

impl Default for CanSection {
    fn default() -> Self {
        Self {
            iface: "can0".into(),
            reopen_ms: Millis::new(1000),
            max_frames_per_tick: 64,
        }
    }
}

/// `[telemetry]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct TelemetrySection {
    /// UDP address telemetry is sent to each planning cycle ("" = off).
    pub address: String,
}

/// `[rt]`: real-time set-up (used with `--rt`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RtSection {
    /// SCHED_FIFO priority of the I/O thread (1..=99); the planner thread gets one less.
    pub priority: i32,
    /// CPU the I/O thread is pinned to (-1: no pinning).
    pub io_cpu: i32,
    /// CPU the planner thread is pinned to (-1: no pinning).
    pub planner_cpu: i32,
    /// Lock all memory (mlockall).
    pub lock_memory: bool,
}

impl Default for RtSection {
    fn default() -> Self {
        Self {
            priority: 50,
            io_cpu: 1,
            planner_cpu: 0,
            lock_memory: true,
        }
    }
}

/// `[log]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LogSection {
    /// error, warn, info, debug or trace.
    pub level: String,
    /// Print a statistics line this often (0 = never).
    pub stats_every_ms: Millis,
}

impl Default for LogSection {
    fn default() -> Self {
        Self {
            level: "info".into(),
            stats_every_ms: Millis::from_secs(10),
        }
    }
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct FileConfig {
    /// The planner (`PlannerConfig`; `crate::params::PARAMS` says which defaults are the paper's).
    pub planner: PlannerConfig,
    /// The Scout Mini driver.
    pub drive: DriveConfig,
    /// The watchdog.
    pub watchdog: WatchdogConfig,
    /// Loop timing.
    pub timing: TimingConfig,
    /// `[wire]`: where tracks come from (listen address, allow-list, key, freshness).
    pub wire: WireSection,
    /// `[can]`: the SocketCAN interface.
    pub can: CanSection,
    /// `[telemetry]`: where telemetry goes.
    pub telemetry: TelemetrySection,
    /// Real-time set-up.
    pub rt: RtSection,
    /// `[log]`: level and statistics period.
    pub log: LogSection,
}

/// A configuration checked and converted for the loop.
#[derive(Debug, Clone)]
pub struct Validated {
    /// Loop parameters.
    pub params: FirmwareParams,
    /// Listen address.
    pub listen: SocketAddr,
    /// Allowed sources.
    pub allow: AllowList,
    /// Log level.
    pub level: log::LevelFilter,
}

/// Why a configuration file was refused.
#[derive(Debug)]
pub enum FileError {
    /// The file cannot be read.
    Read {
        /// The file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Not TOML, an unknown key or a value of the wrong type (the parser's message names
    /// the key and the line).
    Syntax {
        /// The file ("" for text given directly).
        path: String,
        /// What the parser said.
        source: toml::de::Error,
    },
    /// A value outside its range (the same error as the core's validation).
    Invalid(ConfigError),
}

impl std::fmt::Display for FileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FileError::Read { path, source } => {
                write!(f, "cannot read configuration file {path}: {source}")
            }
            FileError::Syntax { path, source } if path.is_empty() => {
                write!(f, "configuration: {source}")
            }
            FileError::Syntax { path, source } => write!(f, "{path}: configuration: {source}"),
            FileError::Invalid(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for FileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            FileError::Read { source, .. } => Some(source),
            FileError::Syntax { source, .. } => Some(source),
            FileError::Invalid(e) => Some(e),
        }
    }
}

impl From<ConfigError> for FileError {
    fn from(e: ConfigError) -> Self {
        FileError::Invalid(e)
    }
}

impl FileConfig {
    /// Parses TOML text (unknown keys and wrong types are errors naming the key).
    pub fn parse(text: &str) -> Result<Self, FileError> {
        toml::from_str(text).map_err(|source| FileError::Syntax {
            path: String::new(),
            source,
        })
    }

    /// Reads and parses a file.
    pub fn load(path: &str) -> Result<Self, FileError> {
        let text = std::fs::read_to_string(path).map_err(|source| FileError::Read {
            path: path.into(),
            source,
        })?;
        toml::from_str(&text).map_err(|source| FileError::Syntax {
            path: path.into(),
            source,
        })
    }

    /// The file text of this configuration.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// Checks every field (the first problem is returned, naming the field).
    pub fn validate(&self) -> Result<Validated, ConfigError> {
        self.planner.validate()?;
        self.drive.validate()?;
        self.watchdog.validate()?;
        self.timing.validate()?;
        if self.planner.dt_ms != self.timing.plan_period_ms {
            return Err(ConfigError::new("planner.dt_ms", Problem::OutOfRange));
        }
        let w = &self.wire;
        let listen: SocketAddr = w
            .listen
            .parse()
            .map_err(|_| ConfigError::new("wire.listen", Problem::Unparsable))?;
        let mut allow = AllowList::new();
        if w.allow.is_empty() {
            return Err(ConfigError::new("wire.allow", Problem::Empty));
        }
        if w.allow.len() > MAX_SOURCES {
            return Err(ConfigError::new("wire.allow", Problem::TooLarge));
        }
        for a in &w.allow {
            let ip: IpAddr = a
                .parse()
                .map_err(|_| ConfigError::new("wire.allow", Problem::Unparsable))?;
            let _ = allow.push(ip);
        }
        duration("wire.max_age_ms", w.max_age_ms, 10, 10_000)?;
        duration("wire.max_future_ms", w.max_future_ms, 0, 10_000)?;
        within("wire.min_confidence", w.min_confidence, 0.0, 1.0)?;
        within(
            "wire.max_datagrams_per_tick",
            w.max_datagrams_per_tick,
            1,
            256,
        )?;
        within("wire.mark_margin", w.mark_margin, 1, 1_000_000)?;
        within("wire.max_seq_jump", w.max_seq_jump, 0, 1 << 48)?;
        duration("wire.map_timeout_ms", w.map_timeout_ms, 0, 60_000)?;
        if self.can.iface.is_empty() {
            return Err(ConfigError::new("can.iface", Problem::Empty));
        }
        if self.can.iface.len() > 15 {
            return Err(ConfigError::new("can.iface", Problem::TooLarge));
        }
        duration("can.reopen_ms", self.can.reopen_ms, 10, 60_000)?;
        within(
            "can.max_frames_per_tick",
            self.can.max_frames_per_tick,
            1,
            1024,
        )?;
        let telemetry = if self.telemetry.address.is_empty() {
            None
        } else {
            Some(
                self.telemetry
                    .address
                    .parse::<SocketAddr>()
                    .map_err(|_| ConfigError::new("telemetry.address", Problem::Unparsable))?,
            )
        };
        within("rt.priority", self.rt.priority, 1, 99)?;
        within("rt.io_cpu", self.rt.io_cpu, -1, 1023)?;
        within("rt.planner_cpu", self.rt.planner_cpu, -1, 1023)?;
        let level = parse_level(&self.log.level)
            .ok_or_else(|| ConfigError::new("log.level", Problem::Unparsable))?;
        Ok(Validated {
            params: FirmwareParams {
                timing: self.timing,
                drive: self.drive,
                watchdog: self.watchdog,
                rx: RxConfig {
                    max_age: w.max_age_ms,
                    max_future: w.max_future_ms,
                    max_seq_jump: w.max_seq_jump,
                    mark_margin: w.mark_margin as u64,
                },
                min_confidence: w.min_confidence,
                map_timeout_ms: w.map_timeout_ms,
                max_datagrams_per_tick: w.max_datagrams_per_tick as usize,
                max_frames_per_tick: self.can.max_frames_per_tick as usize,
                telemetry,
                log_commands: false,
            },
            listen,
            allow,
            level,
        })
    }
}

impl FileConfig {
    /// The value at `name` (a TOML path) of this configuration, as [`Self::to_toml`] writes it
    /// (`None` for a path that names no parameter).
    pub fn value(&self, name: &str) -> Option<toml::Value> {
        let mut v: toml::Value = toml::from_str(&self.to_toml()).ok()?;
        for part in name.split('.') {
            v = v.as_table_mut()?.remove(part)?;
        }
        (!v.is_table()).then_some(v)
    }
}

/// The parameter table ([`PARAMS`]) as Markdown, one row per parameter, with each default read
/// from `FileConfig::default()` (`adap-rpf --print-params`; the README's copy is kept equal
/// to it by a test).
pub fn params_markdown() -> String {
    let defaults = FileConfig::default();
    let cell = |s: &str| s.replace('|', "\\|");
    let mut out = String::from(
        "| parameter | unit | default | paper / reference | range | description |\n\
         |---|---|---|---|---|---|\n",
    );
    for p in PARAMS {
        let default = defaults
            .value(p.name)
            .map(|v| v.to_string())
            .unwrap_or_else(|| "(no such key)".into());
        let range = match (&p.range, defaults.value(p.name)) {
            (Range::Any, Some(toml::Value::Boolean(_))) => "true, false".into(),
            (r, _) => r.to_string(),
        };
        out.push_str(&format!(
            "| `{}` | {} | `{}` | {} | {} | {} |\n",
            p.name,
            p.unit,
            cell(&default),
            cell(p.paper),
            cell(&range),
            cell(p.description)
        ));
    }
    out
}

/// `--help`'s configuration section: the file's sections and how many parameters each has,
/// from [`PARAMS`].
pub fn help_section() -> String {
    let mut sections: Vec<(&str, usize)> = Vec::new();
    for p in PARAMS {
        let s = p.name.rsplit_once('.').map_or("", |(s, _)| s);
        match sections.last_mut() {
            Some((last, n)) if *last == s => *n += 1,
            _ => sections.push((s, 1)),
        }
    }
    let mut out = format!(
        "CONFIGURATION: {} parameters in the --config file's sections (unknown keys are errors):\n",
        PARAMS.len()
    );
    let mut line = String::from(" ");
    for (i, (s, n)) in sections.iter().enumerate() {
        let item = format!(
            " [{s}] {n}{}",
            if i + 1 < sections.len() { "," } else { "" }
        );
        if line.len() + item.len() > 78 {
            out.push_str(&line);
            out.push('\n');
            line = String::from(" ");
        }
        line.push_str(&item);
    }
    out.push_str(&line);
    out.push_str(
        "\n  --print-params lists each one: unit, default, paper value, range, meaning\n  \
         (Markdown); --print-config prints the effective values as TOML.\n",
    );
    out
}

/// A log level by name.
pub fn parse_level(s: &str) -> Option<log::LevelFilter> {
    Some(match s {
        "off" => log::LevelFilter::Off,
        "error" => log::LevelFilter::Error,
        "warn" => log::LevelFilter::Warn,
        "info" => log::LevelFilter::Info,
        "debug" => log::LevelFilter::Debug,
        "trace" => log::LevelFilter::Trace,
        _ => return None,
    })
}

/// Reads a hex key file. The file must not be readable or writable by group or others
/// (`install -m 600`): a key others can read is no key.
pub fn load_key(path: &str) -> Result<crate::wire::Key, KeyFileError> {
    use std::os::unix::fs::PermissionsExt;
    let read = |source| KeyFileError::Read {
        path: path.into(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(read)?;
    let mode = meta.permissions().mode() & 0o777;
    if mode & 0o077 != 0 {
        return Err(KeyFileError::Exposed {
            path: path.into(),
            mode,
        });
    }
    let text = std::fs::read_to_string(path).map_err(read)?;
    crate::wire::Key::from_hex(&text).map_err(|error| KeyFileError::Format {
        path: path.into(),
        error,
    })
}

/// Why a key file was refused.
#[derive(Debug)]
pub enum KeyFileError {
    /// The file cannot be read.
    Read {
        /// The file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Group or others may read or write it.
    Exposed {
        /// The file.
        path: String,
        /// Its permission bits.
        mode: u32,
    },
    /// Not a key: wrong length or not hex.
    Format {
        /// The file.
        path: String,
        /// What is wrong with its text.
        error: crate::wire::KeyError,
    },
}

impl std::fmt::Display for KeyFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            KeyFileError::Read { path, source } => {
                write!(f, "cannot read key file {path}: {source}")
            }
            KeyFileError::Exposed { path, mode } => write!(
                f,
                "key file {path} has mode {mode:04o}: it must not be accessible by group or \
                 others (chmod 600 {path})"
            ),
            KeyFileError::Format { path, error } => write!(f, "key file {path}: {error}"),
        }
    }
}

impl std::error::Error for KeyFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            KeyFileError::Read { source, .. } => Some(source),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = FileConfig::default();
        c.validate().unwrap();
        let text = c.to_toml();
        assert_eq!(FileConfig::parse(&text).unwrap(), c);
        assert_eq!(FileConfig::parse("").unwrap(), c);
    }

    #[test]
    fn critic_switches_default_on_and_unknown_critics_are_refused() {
        // A file written before the switches existed loads with every critic on.
        let old = "[planner.sample]\nw_occ = 5.0\n[planner.mppi]\nw_enc = 60.0\n";
        let c = FileConfig::parse(old).unwrap();
        assert_eq!(
            c.planner.sample.critics,
            crate::critic::SampleCritics::ALL_ON
        );
        assert_eq!(c.planner.mppi.critics, crate::critic::MppiCritics::ALL_ON);
        let c = FileConfig::parse(
            "[planner.sample.critics]\ntravel = false\n[planner.mppi.critics]\ncollision = false\n",
        )
        .unwrap();
        assert!(!c.planner.sample.critics.travel && c.planner.sample.critics.distance);
        assert!(!c.planner.mppi.critics.collision && c.planner.mppi.critics.goal);
        let e = FileConfig::parse("[planner.mppi.critics]\nobstacles = false\n").unwrap_err();
        assert!(e.to_string().contains("obstacles"), "{e}");
    }

    #[test]
    fn errors_name_the_field() {
        let e = FileConfig::parse("[drive]\nv_maxx = 1.0\n").unwrap_err();
        assert!(e.to_string().contains("v_maxx"), "{e}");
        let e = FileConfig::parse("[watchdog]\ntrack_timeout_ms = \"x\"\n").unwrap_err();
        assert!(e.to_string().contains("track_timeout_ms"), "{e}");
        let e = FileConfig::parse("[planner.mppi]\nrestart_seed = \"sideways\"\n").unwrap_err();
        assert!(e.to_string().contains("restart_seed"), "{e}");
        let ok = FileConfig::parse("[planner.mppi]\nrestart_seed = \"detour\"\n").unwrap();
        assert_eq!(
            ok.planner.mppi.restart_seed,
            crate::config::RestartSeed::Detour
        );
        // A duration is whole milliseconds: a fraction or a negative number is refused by
        // the parser, naming the key.
        for text in [
            "[planner]\ndt_ms = 100.5\n",
            "[planner]\ndt_ms = -1\n",
            "[planner.occlusion]\nsearch_ms = 1e12\n",
        ] {
            let e = FileConfig::parse(text).unwrap_err();
            assert!(matches!(e, FileError::Syntax { .. }), "{text}: {e}");
            assert!(e.to_string().contains("_ms"), "{text}: {e}");
        }
        let bad = |t: &str| FileConfig::parse(t).unwrap().validate().unwrap_err();
        let cases = [
            (
                "[planner]\ndt_ms = 0\n",
                "planner.dt_ms",
                Problem::NotPositive,
            ),
            (
                "[planner.sample]\nr_min = 9.0\n",
                "planner.sample.r_min",
                Problem::NotBelowUpper,
            ),
            ("[drive]\nv_max = 9.0\n", "drive.v_max", Problem::OutOfRange),
            (
                "[timing]\nrelease_offset_ms = 0\n",
                "timing.release_offset_ms",
                Problem::NotPositive,
            ),
            (
                "[wire]\nlisten = \"nowhere\"\n",
                "wire.listen",
                Problem::Unparsable,
            ),
            (
                "[wire]\nallow = [\"10.0.0.300\"]\n",
                "wire.allow",
                Problem::Unparsable,
            ),
            ("[wire]\nallow = []\n", "wire.allow", Problem::Empty),
            (
                "[wire]\nmin_confidence = 2.0\n",
                "wire.min_confidence",
                Problem::OutOfRange,
            ),
            (
                "[wire]\nmax_age_ms = 5\n",
                "wire.max_age_ms",
                Problem::NotPositive,
            ),
            (
                "[telemetry]\naddress = \"x\"\n",
                "telemetry.address",
                Problem::Unparsable,
            ),
            ("[can]\niface = \"\"\n", "can.iface", Problem::Empty),
            (
                "[can]\niface = \"a-very-long-name\"\n",
                "can.iface",
                Problem::TooLarge,
            ),
            ("[rt]\npriority = 0\n", "rt.priority", Problem::OutOfRange),
            (
                "[rt]\nplanner_cpu = -2\n",
                "rt.planner_cpu",
                Problem::OutOfRange,
            ),
            (
                "[log]\nlevel = \"loud\"\n",
                "log.level",
                Problem::Unparsable,
            ),
            (
                "[timing]\nplan_period_ms = 200\n",
                "planner.dt_ms",
                Problem::OutOfRange,
            ),
            (
                "[planner.predict]\nmax_unseen_ms = 0\n",
                "planner.predict.max_unseen_ms",
                Problem::NotPositive,
            ),
        ];
        for (text, field, problem) in cases {
            assert_eq!(bad(text), ConfigError::new(field, problem), "{text}");
        }
        // The message names the field and its valid range from the parameter table.
        assert_eq!(
            bad("[watchdog]\nfeedback_timeout_ms = 600\n").to_string(),
            "configuration field `watchdog.feedback_timeout_ms` exceeds the compile-time \
             capacity or its upper bound (valid: [20, 450] ms)"
        );
    }

    fn keys(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
        if let toml::Value::Table(t) = v {
            for (k, v) in t {
                let p = format!("{prefix}{k}");
                keys(v, &format!("{p}."), out);
                out.push(p);
            }
        }
    }

    #[test]
    fn the_deployed_file_documents_every_parameter_and_validates() {
        let text = include_str!("../../deploy/adap-rpf.toml");
        let c = FileConfig::parse(text).unwrap();
        c.validate().unwrap();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        keys(&toml::from_str(text).unwrap(), "", &mut a);
        keys(
            &toml::from_str(&FileConfig::default().to_toml()).unwrap(),
            "",
            &mut b,
        );
        a.sort();
        b.sort();
        assert_eq!(a, b, "deploy/adap-rpf.toml must list every parameter");
        assert_eq!(c.planner.limits.v_max, 1.2);
    }

    #[test]
    fn key_files() {
        let p = std::env::temp_dir().join(format!("adap-rpf-key-{}", std::process::id()));
        std::fs::write(&p, "00112233445566778899aabbccddeeff\n").unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = load_key(p.to_str().unwrap()).unwrap_err();
        assert!(
            matches!(e, KeyFileError::Exposed { mode: 0o644, .. }),
            "{e}"
        );
        let e = e.to_string();
        assert!(e.contains(p.to_str().unwrap()) && e.contains("0644"), "{e}");
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o640)).unwrap();
        assert!(load_key(p.to_str().unwrap()).is_err(), "group-readable");
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        assert!(load_key(p.to_str().unwrap()).is_ok());
        std::fs::write(&p, "0011").unwrap();
        let e = load_key(p.to_str().unwrap()).unwrap_err();
        assert!(matches!(e, KeyFileError::Format { .. }), "{e}");
        assert!(e.to_string().contains("16 to 64"), "{e}");
        let _ = std::fs::remove_file(&p);
        let e = load_key("/nonexistent/key").unwrap_err();
        assert!(matches!(e, KeyFileError::Read { .. }), "{e}");
        assert!(e.to_string().contains("cannot read"), "{e}");
    }
}
