// Builds the C++ half of the Ceres bridge (ffi/) and links Debian's Ceres.
fn main() {
    cxx_build::bridge("src/solver/bridge.rs")
        .file("ffi/ceres_bridge.cc")
        .include("/usr/include/eigen3")
        .flag_if_supported("-std=c++17")
        .flag_if_supported("-O2")
        .flag_if_supported("-Wno-unused-parameter")
        .compile("icgvins_ceres_bridge");
    println!("cargo:rustc-link-lib=ceres");
    println!("cargo:rustc-link-lib=glog");
    println!("cargo:rerun-if-changed=ffi/ceres_bridge.cc");
    println!("cargo:rerun-if-changed=ffi/ceres_bridge.h");
    println!("cargo:rerun-if-changed=src/solver/bridge.rs");
}
