//! The encoder options of `generate` reach the encoder: each changes the KTX2 file as its
//! `--help` says (RDO and a lower ETC1S quality make it smaller; the RDO dictionary and the
//! ETC1S compression level change the bytes).

use std::path::Path;
use std::process::Command;

use crate::common::inputs::ok;

/// The KTX2 file `pamip generate` writes for `pam-box` on the demo atlas with `args`.
fn ktx2(dir: &Path, name: &str, args: &[&str]) -> Vec<u8> {
    let out = dir.join(name);
    ok(Command::new(env!("CARGO_BIN_EXE_pamip"))
        .arg("generate")
        .arg(dir.join("demo/demo.obj"))
        .args(["-m", "pam-box", "-f", "ktx2", "--out"])
        .arg(&out)
        .args(args)
        .output()
        .unwrap());
    std::fs::read(out.join("demo_texture.pam-box.ktx2")).unwrap()
}

/// `small` is smaller than `large` (`what` names them, in this order).
fn assert_smaller(small: &[u8], large: &[u8], what: &str) {
    let (a, b) = (small.len(), large.len());
    assert!(a < b, "{what}: {a} and {b} bytes");
}

#[test]
fn encoder_options_change_the_file_as_documented() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let ex = pamip::demo::example(128);
    pamip::demo::write_example(&ex, &d.join("demo")).unwrap();

    let uastc = ktx2(d, "u", &["--codec", "uastc"]);
    let rdo = ktx2(d, "r", &["--codec", "uastc", "--uastc-rdo", "2"]);
    assert_smaller(&rdo, &uastc, "RDO, without");
    let dict = ktx2(
        d,
        "rd",
        &[
            "--codec",
            "uastc",
            "--uastc-rdo",
            "2",
            "--uastc-rdo-dict",
            "64",
        ],
    );
    assert_ne!(dict, rdo, "--uastc-rdo-dict changed nothing");

    let q255 = ktx2(d, "e1", &["--codec", "etc1s", "--etc1s-quality", "255"]);
    let q16 = ktx2(d, "e2", &["--codec", "etc1s", "--etc1s-quality", "16"]);
    assert_smaller(&q16, &q255, "quality 16, 255");
    let level0 = ktx2(d, "e3", &["--codec", "etc1s", "--etc1s-level", "0"]);
    let level4 = ktx2(d, "e4", &["--codec", "etc1s", "--etc1s-level", "4"]);
    assert_ne!(level0, level4, "--etc1s-level changed nothing");
}
