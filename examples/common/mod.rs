//! What the Basis Universal comparisons share (`compare_basisu`, `compare_sizes`): the UASTC
//! settings given to both tools, and running a command.

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

/// UASTC level 2 with zstd level 18: pamip's options.
pub const UASTC_2_PAMIP: &[&str] = &[
    "--codec",
    "uastc",
    "--uastc-quality",
    "2",
    "--zstd-level",
    "18",
];

/// The same for basisu.
pub const UASTC_2_BASISU: &[&str] = &[
    "-uastc",
    "-uastc_level",
    "2",
    "-ktx2",
    "-ktx2_zstandard_level",
    "18",
];

/// The pamip binary built beside the examples.
pub fn pamip_binary() -> PathBuf {
    std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .join("../pamip")
}

/// Runs `cmd`, panicking with its output if it fails; returns its wall time in seconds.
pub fn run(cmd: &mut Command) -> f64 {
    let t = Instant::now();
    let o = cmd.output().expect("command runs");
    assert!(
        o.status.success(),
        "{cmd:?}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    t.elapsed().as_secs_f64()
}
