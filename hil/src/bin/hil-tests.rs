//! The HIL test driver: runs inside the VM (or on a host with vcan), starts the emulator,
//! the firmware and the crowd world as processes, injects faults, measures on the bus, and
//! prints one `HIL <name> PASS <figures>` / `HIL <name> FAIL <why>` line per test.

use std::process::Command;

fn test_bus(dir: &std::path::Path) -> Result<String, String> {
    let out = Command::new(dir.join("can-probe"))
        .arg("vcan0")
        .output()
        .map_err(|e| format!("cannot start can-probe: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("HIL can-probe "))
        .unwrap_or("");
    match line.strip_prefix("HIL can-probe PASS ") {
        Some(fig) if out.status.success() => Ok(fig.to_string()),
        _ => Err(format!("can-probe: {}", line.trim())),
    }
}

fn main() {
    let dir = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.to_path_buf()))
        .unwrap_or_else(|| ".".into());
    let names: Vec<String> = std::env::args().skip(1).collect();
    let mut failed = 0;
    for name in &names {
        let r = match name.as_str() {
            "bus" => test_bus(&dir),
            other => Err(format!("test '{other}' not implemented yet")),
        };
        match r {
            Ok(fig) => println!("HIL {name} PASS {fig}"),
            Err(why) => {
                failed += 1;
                println!("HIL {name} FAIL {why}");
            }
        }
    }
    std::process::exit(if failed == 0 { 0 } else { 1 });
}
