//! Build script: `intel_tex_2`'s prebuilt ISPC kernels (BC4/BC5/BC7 encoders, src/encode) call
//! into the C++ runtime, which nothing else links for them.

fn main() {
    let target = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if target == "linux" || target == "android" {
        println!("cargo:rustc-link-lib=dylib=stdc++");
    } else if target == "macos" || target == "ios" {
        println!("cargo:rustc-link-lib=dylib=c++");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
