//! Build script of the Pico board crate: puts memory.x where the cortex-m-rt linker script finds
//! it, passes the linker scripts, and embeds the TMF882x application image when one is given.
//!
//! The ams measurement application that the TMF8820/21 needs downloaded at every power-up is
//! ams's, under ams's licence, and is not in this repository. Build with
//! `TMF882X_IMAGE=/path/to/image.bin TMF882X_IMAGE_START=0x....` (the load address the ams image
//! comes with) to embed it; without both, the firmware still runs as a pulser and only brings a
//! sensor up if it already runs its application (firmware/README.md, "The sensor image").

use std::env;
use std::fs;
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x next to Cargo.toml");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rustc-link-arg-bins=--nmagic");
    println!("cargo:rustc-link-arg-bins=-Tlink.x");

    println!("cargo:rerun-if-env-changed=TMF882X_IMAGE");
    println!("cargo:rerun-if-env-changed=TMF882X_IMAGE_START");
    let image = env::var("TMF882X_IMAGE").ok().filter(|s| !s.is_empty());
    let start = env::var("TMF882X_IMAGE_START")
        .ok()
        .filter(|s| !s.is_empty());
    let code = match (image, start) {
        (Some(path), Some(start)) => {
            let path =
                fs::canonicalize(&path).unwrap_or_else(|e| panic!("TMF882X_IMAGE={path}: {e}"));
            let digits = start.trim_start_matches("0x").trim_start_matches("0X");
            let start = u16::from_str_radix(digits, 16).unwrap_or_else(|e| {
                panic!("TMF882X_IMAGE_START={start}: not a 16-bit hex address: {e}")
            });
            println!("cargo:rerun-if-changed={}", path.display());
            format!(
                "pub const SENSOR_IMAGE: Option<(&[u8], u16)> = Some((include_bytes!({:?}), 0x{start:04x}));\n",
                path.display().to_string()
            )
        }
        (None, None) => "pub const SENSOR_IMAGE: Option<(&[u8], u16)> = None;\n".to_string(),
        _ => panic!("set both TMF882X_IMAGE and TMF882X_IMAGE_START, or neither"),
    };
    fs::write(out.join("sensor_image.rs"), code).expect("write sensor_image.rs");
}
