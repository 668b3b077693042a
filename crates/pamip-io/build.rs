//! Build script.
//!
//! * `intel_tex_2`'s prebuilt ISPC kernels (BC4/BC5/BC7 encoders, src/encode) call into the
//!   C++ runtime, which nothing else links for them.
//! * `shim/basisu_params.cpp`: three Basis Universal encoder settings the `basis-universal`
//!   crates do not expose (ETC1S compression level, UASTC RDO dictionary size and RDO
//!   multithreading), compiled against the headers of the `basis-universal-sys` source that
//!   Cargo built (the exact version pinned in Cargo.toml), found in Cargo's registry source
//!   directory or at `PAMIP_BASISU_SYS_DIR`.

use std::path::{Path, PathBuf};

/// Must match the `basis-universal-sys` requirement `=X` in Cargo.toml.
const BASISU_SYS: &str = "basis-universal-sys-0.3.1";

fn main() {
    let target = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if target == "linux" || target == "android" {
        println!("cargo:rustc-link-lib=dylib=stdc++");
    } else if target == "macos" || target == "ios" {
        println!("cargo:rustc-link-lib=dylib=c++");
    }
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=shim/basisu_params.cpp");
    println!("cargo:rerun-if-env-changed=PAMIP_BASISU_SYS_DIR");

    let sys = basisu_sys_dir().unwrap_or_else(|| {
        panic!(
            "pamip-io: cannot find the source of {BASISU_SYS} (looked in $CARGO_HOME/registry/src/*/); \
             set PAMIP_BASISU_SYS_DIR to its directory"
        )
    });
    // The defines and warnings basis-universal-sys builds its library with.
    cc::Build::new()
        .cpp(true)
        .define("BASISD_SUPPORT_KTX2_ZSTD", "0")
        .flag_if_supported("--std=c++11")
        .flag_if_supported("-fvisibility=hidden")
        .flag_if_supported("-fno-strict-aliasing")
        .flag_if_supported("-Wno-unused-parameter")
        .flag_if_supported("-Wno-unused-variable")
        .flag_if_supported("-Wno-unused-value")
        .flag_if_supported("-Wno-unused-local-typedefs")
        .flag_if_supported("-Wno-class-memaccess")
        .warnings(false)
        .include(sys.join("vendor"))
        .file("shim/basisu_params.cpp")
        .compile("pamip_basisu_shim");
}

fn basisu_sys_dir() -> Option<PathBuf> {
    let ok = |p: &Path| {
        p.join("vendor/basis_universal/encoder/basisu_comp.h")
            .is_file()
    };
    if let Some(d) = std::env::var_os("PAMIP_BASISU_SYS_DIR").map(PathBuf::from) {
        return ok(&d).then_some(d);
    }
    let home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")))?;
    let mut found: Vec<PathBuf> = std::fs::read_dir(home.join("registry/src"))
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.path().join(BASISU_SYS))
        .filter(|p| ok(p))
        .collect();
    found.sort();
    found.into_iter().next()
}
