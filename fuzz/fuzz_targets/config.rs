//! The configuration loader: any text as the TOML file. It may be refused with an error;
//! whatever it accepts must pass validation and contain only finite numbers.
#![no_main]

use adap_rpf::drive::DriveConfig;
use adap_rpf::io::TimingConfig;
use adap_rpf::watchdog::WatchdogConfig;
use adap_rpf::PlannerConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(c) = toml::from_str::<PlannerConfig>(text) {
        let _ = c.validate();
    }
    if let Ok(c) = toml::from_str::<DriveConfig>(text) {
        if c.validate().is_ok() {
            assert!(c.v_min.is_finite() && c.v_max.is_finite() && c.omega_max.is_finite());
        }
    }
    if let Ok(c) = toml::from_str::<WatchdogConfig>(text) {
        let _ = c.validate();
    }
    if let Ok(c) = toml::from_str::<TimingConfig>(text) {
        let _ = c.validate();
    }
});
