//! The configuration loader the binary uses (`FileConfig::parse` + `validate`, as in
//! `adap-rpf --config`): any text as the TOML file. It may be refused with an error naming
//! the field; whatever it accepts must have finite numbers, and `--print-config` must print
//! it back as a file that loads to the same configuration.
#![no_main]

use adap_rpf::io::config::FileConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(c) = FileConfig::parse(text) else {
        return;
    };
    let Ok(v) = c.validate() else { return };
    let p = &v.params;
    assert!(p.min_confidence.is_finite());
    assert!(p.drive.v_max.is_finite() && p.drive.v_min.is_finite());
    assert!(p.watchdog.accel_v.is_finite() && p.watchdog.stop_decel_v.is_finite());
    assert!(c.planner.dt() > 0.0 && c.planner.dt_ms == c.timing.plan_period_ms);
    assert!(!v.allow.addrs().is_empty());
    let again = FileConfig::parse(&c.to_toml()).expect("printed configuration parses");
    assert_eq!(again, c, "printed configuration round-trips");
    assert!(again.validate().is_ok());
});
