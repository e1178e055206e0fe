//! The parameter table (`src/params.rs`) against the configuration it describes: one row per
//! key, ranges that the validation accepts at their ends and rejects just outside (naming the
//! parameter), the README's generated copy, `deploy/adap-rpf.toml` and `--help`.

use adap_rpf::io::config::{params_markdown, FileConfig};
use adap_rpf::params::{find, Bound, Range, PARAMS};

/// Range ends whose rejection names another parameter (validation bugs; none left: the
/// three this test found in the speed and turn-rate limits are fixed).
const MISNAMED: &[&str] = &[];

fn leaf_keys(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
    if let toml::Value::Table(t) = v {
        for (k, v) in t {
            let p = format!("{prefix}{k}");
            if v.is_table() {
                leaf_keys(v, &format!("{p}."), out);
            } else {
                out.push(p);
            }
        }
    }
}

fn default_tree() -> toml::Value {
    toml::from_str(&FileConfig::default().to_toml()).unwrap()
}

fn keys_of(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    leaf_keys(&toml::from_str(text).unwrap(), "", &mut out);
    out
}

#[test]
fn every_key_has_exactly_one_row_and_every_row_a_key() {
    let keys = keys_of(&FileConfig::default().to_toml());
    for k in &keys {
        let rows = PARAMS.iter().filter(|p| p.name == k).count();
        assert_eq!(
            rows, 1,
            "configuration key `{k}` has {rows} rows in src/params.rs"
        );
    }
    for p in PARAMS {
        assert!(
            keys.iter().any(|k| k == p.name),
            "src/params.rs row `{}` names no configuration key",
            p.name
        );
        assert!(!p.description.is_empty(), "{}: no description", p.name);
        assert!(
            ["paper ", "ref. ", "—"]
                .iter()
                .any(|s| p.paper.starts_with(s)),
            "{}: the paper column starts with `paper `, `ref. ` or `—`, not {:?}",
            p.name,
            p.paper
        );
    }
}

#[test]
fn stated_defaults_are_the_default_impls() {
    // The table states no default of its own: the printed one is read from the serialised
    // `FileConfig::default()`, so it is checked here against a fresh serialisation.
    let tree = default_tree();
    let md = params_markdown();
    for p in PARAMS {
        let mut v = &tree;
        for part in p.name.split('.') {
            v = &v[part];
        }
        let row = format!("| `{}` | {} | `{}` |", p.name, p.unit, v);
        assert!(
            md.contains(&row),
            "printed default of {}: want {row}",
            p.name
        );
        assert_eq!(FileConfig::default().value(p.name).as_ref(), Some(v));
    }
}

fn set(tree: &toml::Value, name: &str, value: toml::Value) -> String {
    let mut tree = tree.clone();
    let mut v = &mut tree;
    for part in name.split('.') {
        v = &mut v[part];
    }
    *v = value;
    toml::to_string(&tree).unwrap()
}

/// Parses and validates; `Err` with the message when either refuses.
fn check(text: &str) -> Result<(), String> {
    FileConfig::parse(text)
        .map_err(|e| e.to_string())?
        .validate()
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn number(tree: &toml::Value, b: Bound) -> Option<(f64, bool, Option<&'static str>)> {
    let key = |k: &str| {
        let mut v = tree;
        for part in k.split('.') {
            v = &v[part];
        }
        v.as_float()
            .or_else(|| v.as_integer().map(|i| i as f64))
            .unwrap()
    };
    match b {
        Bound::Unbounded => None,
        Bound::Incl(x) => Some((x, true, None)),
        Bound::Excl(x) => Some((x, false, None)),
        Bound::Key(k) => Some((key(k), true, Some(k))),
        Bound::KeyExcl(k) => Some((key(k), false, Some(k))),
    }
}

#[test]
fn range_ends_are_accepted_and_just_outside_rejected_naming_the_parameter() {
    let tree = default_tree();
    let mut checked = 0;
    for p in PARAMS {
        let Range::Between(lo, hi) = p.range else {
            continue;
        };
        let mut v = &tree;
        for part in p.name.split('.') {
            v = &v[part];
        }
        let int = v.is_integer();
        let value = |x: f64| {
            if int {
                toml::Value::Integer(x as i64)
            } else {
                toml::Value::Float(x)
            }
        };
        for (b, upper) in [(lo, false), (hi, true)] {
            let Some((end, incl, other)) = number(&tree, b) else {
                continue;
            };
            let step = if int { 1.0 } else { 1e-3 * end.abs().max(1.0) };
            let outward = if upper { step } else { -step };
            let (inside, outside) = if incl {
                (end, end + outward)
            } else {
                (end - outward, end)
            };
            if let Err(e) = check(&set(&tree, p.name, value(inside))) {
                panic!(
                    "{} = {inside} is inside its range but rejected: {e}",
                    p.name
                );
            }
            let e = check(&set(&tree, p.name, value(outside)))
                .err()
                .unwrap_or_else(|| {
                    panic!("{} = {outside} is outside its range but accepted", p.name)
                });
            // Named: the full path; a parse error (e.g. -1 for an unsigned field) quotes the
            // line `key = value`; a bound set by another parameter may name that one.
            let last = p.name.rsplit('.').next().unwrap();
            let names = e.contains(p.name)
                || (e.starts_with("configuration: TOML parse error")
                    && e.contains(&format!("{last} = ")))
                || other
                    .is_some_and(|o| e.contains(o) || e.contains(o.rsplit('.').next().unwrap()));
            if !MISNAMED.contains(&p.name) {
                assert!(
                    names,
                    "{} = {outside}: the error does not name it: {e}",
                    p.name
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 100, "only {checked} range ends checked");
}

#[test]
fn words_are_accepted_and_others_rejected() {
    let tree = default_tree();
    for p in PARAMS {
        if let Range::OneOf(words) = p.range {
            for w in words {
                check(&set(&tree, p.name, toml::Value::String((*w).into())))
                    .unwrap_or_else(|e| panic!("{} = {w:?}: {e}", p.name));
            }
            let e = check(&set(&tree, p.name, toml::Value::String("bogus".into()))).unwrap_err();
            let last = p.name.rsplit('.').next().unwrap();
            assert!(e.contains(last), "{}: {e}", p.name);
        }
    }
}

/// The README's table between these markers is `adap-rpf --print-params`'s output.
const START: &str = "<!-- parameter table: generated by `adap-rpf --print-params` -->\n";
const END: &str = "<!-- end of the parameter table -->";

#[test]
fn the_readme_table_is_the_generated_one() {
    let readme = include_str!("../README.md");
    let start = readme.find(START).expect("README: start marker") + START.len();
    let end = readme[start..].find(END).expect("README: end marker") + start;
    assert!(
        readme[start..end] == params_markdown(),
        "README.md's parameter table differs from the table in src/params.rs: replace it with \
         the output of `cargo run --bin adap-rpf -- --print-params`"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_adap-rpf"))
        .arg("--print-params")
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(String::from_utf8(out.stdout).unwrap(), params_markdown());
}

#[test]
fn help_points_at_the_full_list() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_adap-rpf"))
        .arg("--help")
        .output()
        .unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    assert!(
        help.contains(&format!("CONFIGURATION: {} parameters", PARAMS.len())),
        "{help}"
    );
    assert!(
        help.contains("[planner.sample] ") && help.contains("--print-params lists"),
        "{help}"
    );
}

#[test]
fn the_deployed_file_keeps_the_defaults_or_says_why() {
    let text = include_str!("../deploy/adap-rpf.toml");
    let defaults = FileConfig::default();
    let mut section = String::new();
    let lines: Vec<&str> = text.lines().collect();
    let mut seen = 0;
    for (i, line) in lines.iter().enumerate() {
        let code = line.split('#').next().unwrap().trim();
        if code.starts_with('[') {
            section = code.trim_matches(|c| c == '[' || c == ']').to_string();
            continue;
        }
        let Some((key, _)) = code.split_once('=') else {
            continue;
        };
        let name = format!("{section}.{}", key.trim());
        assert!(
            find(&name).is_some(),
            "deploy/adap-rpf.toml: `{name}` is not in src/params.rs"
        );
        seen += 1;
        let value: toml::Value = toml::from_str::<toml::Table>(code).unwrap()[key.trim()].clone();
        let default = defaults.value(&name).unwrap();
        if value == default {
            continue;
        }
        // The comment of a changed value, with its continuation lines, names the default and
        // gives a reason.
        let mut comment = line.split_once('#').map_or("", |(_, c)| c).to_string();
        for next in &lines[i + 1..] {
            match next.trim_start().strip_prefix('#') {
                Some(c) if next.starts_with(' ') => comment.push_str(c),
                _ => break,
            }
        }
        let says = format!("default {default}");
        assert!(
            comment.contains(&says) && comment.len() > says.len() + 12,
            "deploy/adap-rpf.toml: `{name} = {value}` differs from the default {default}; its \
             comment must say `{says}` and why"
        );
    }
    assert_eq!(
        seen,
        PARAMS.len(),
        "deploy/adap-rpf.toml lists every parameter"
    );
}

#[test]
fn the_turn_rate_rules_hold_at_the_default_step() {
    // `[−400 / planner.dt_ms, 0]` and `[0, 400 / planner.dt_ms]`: at 100 ms, ±4 rad/s.
    let tree = default_tree();
    let try_ = |name: &str, x: f64| check(&set(&tree, name, toml::Value::Float(x)));
    let (min, max) = ("planner.limits.omega_min", "planner.limits.omega_max");
    for (name, ok, bad) in [
        (min, -4.0, -4.004),
        (min, 0.0, 0.001),
        (max, 4.0, 4.004),
        (max, 0.0, -0.001),
    ] {
        try_(name, ok).unwrap_or_else(|e| panic!("{name} = {ok}: {e}"));
        let e = try_(name, bad).unwrap_err();
        let named = [name, name];
        assert!(named.iter().any(|n| e.contains(n)), "{name} = {bad}: {e}");
    }
}
