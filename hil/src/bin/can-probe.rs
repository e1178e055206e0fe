//! Infrastructure proof: opens the CAN interface twice with the socketcan crate, sends a
//! frame on one socket and receives it on the other. Prints `HIL can-probe PASS|FAIL ...`.

use hil::can;
use socketcan::{EmbeddedFrame, Socket};
use std::time::{Duration, Instant};

fn run(iface: &str) -> Result<String, String> {
    let tx = can::open(iface, Duration::from_millis(200)).map_err(|e| e.to_string())?;
    let rx = can::open(iface, Duration::from_millis(200)).map_err(|e| e.to_string())?;
    let data = [0x00, 0x96, 0, 0, 0, 0, 0, 0];
    let f = can::frame(0x111, &data).ok_or("cannot build frame")?;
    let t0 = Instant::now();
    tx.write_frame(&f).map_err(|e| format!("write: {e}"))?;
    loop {
        if t0.elapsed() > Duration::from_secs(2) {
            return Err("no frame received within 2 s".into());
        }
        match rx.read_frame() {
            Ok(g) if can::std_id(&g) == Some(0x111) && g.data() == data => {
                return Ok(format!(
                    "iface={iface} id=0x111 data=0096000000000000 rtt_us={}",
                    t0.elapsed().as_micros()
                ));
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => return Err(format!("read: {e}")),
        }
    }
}

fn main() {
    let iface = std::env::args().nth(1).unwrap_or_else(|| "vcan0".into());
    match run(&iface) {
        Ok(fig) => println!("HIL can-probe PASS {fig}"),
        Err(why) => {
            println!("HIL can-probe FAIL {why}");
            std::process::exit(1);
        }
    }
}
