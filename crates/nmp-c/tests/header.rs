//! The committed header `include/nmp.h` is what cbindgen generates from the source now: a
//! change of the ABI without the header fails here. `NMP_BLESS=1 cargo test -p nmp-c --test
//! header` writes the fresh header instead.

use std::path::Path;

#[test]
fn the_committed_header_is_current() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut fresh = Vec::new();
    cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen parses src/lib.rs")
        .write(&mut fresh);
    let fresh = String::from_utf8(fresh).expect("utf-8");
    let path = dir.join("include/nmp.h");
    if std::env::var_os("NMP_BLESS").is_some() {
        std::fs::write(&path, &fresh).expect("write include/nmp.h");
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == fresh,
        "include/nmp.h differs from a fresh generation from src/lib.rs: rerun with NMP_BLESS=1 \
         (cargo test -p nmp-c --test header) and commit it"
    );
}
