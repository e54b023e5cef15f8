//! lowcost-ins: the strapdown inertial navigation system of the ETH Zurich thesis "Low Cost
//! Inertial Navigation System" (2000) — ADXL210 accelerometers, Murata ENC03/ENV05 gyros, an
//! AD780 temperature channel, a 12-bit DAQ — with a live Rerun Cockpit.
//!
//! Data flows `source` (acquisition thread) → `nav` (navigation thread) → `viz` (Rerun), wired
//! by `pipeline`. `board` describes the analog chain both the simulator and the navigation use;
//! `attitude` holds the one Euler-angle convention of the program.

/// `println!` for the commands that print a report (drift, bench, scenarios), as an
/// expression of type `io::Result<()>`: a closed standard output (`drift | head`) becomes an
/// error the command returns — and `main` ends quietly on — where `println!` would panic.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($arg)*)
    }};
}

pub mod accuracy;
pub mod allan;
pub mod app;
pub mod attitude;
pub mod bench;
pub mod board;
pub mod calibrate;
pub mod cli;
pub mod commands;
pub mod consts;
pub mod controls;
pub mod drift;
pub mod export;
pub mod geodesy;
pub mod nav;
pub mod nmea;
pub mod output;
pub mod pipeline;
pub mod progress;
pub mod recording;
pub mod sample;
pub mod score;
pub mod series;
pub mod soak;
pub mod source;
pub mod toml_file;
pub mod usage;
pub mod viz;
