//! Puts memory.x where cortex-m-rt's link.x finds it, and numbers the build
//! (`FIRMWARE_BUILD_ID`: FNV-1a over the image's sources and tables).
use std::{env, fs, path::PathBuf};

fn main() {
    let mut id = 0x811c_9dc5u32;
    let mut sources: Vec<PathBuf> = fs::read_dir("src/bin")
        .expect("src/bin is readable")
        .chain(fs::read_dir("src").expect("src is readable"))
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|path| path.is_file())
        .collect();
    sources.extend(["table.bin", "table-combined.bin", "Cargo.toml"].map(PathBuf::from));
    sources.sort();
    for path in &sources {
        for byte in fs::read(path).expect("the image's sources are readable") {
            id ^= u32::from(byte);
            id = id.wrapping_mul(0x0100_0193);
        }
        println!("cargo:rerun-if-changed={}", path.display());
    }
    println!("cargo:rustc-env=FIRMWARE_BUILD_ID={id:08x}");
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is readable");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
}
