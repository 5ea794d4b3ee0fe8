//! The committed header `include/dnnctl.h` is what cbindgen makes of `src/lib.rs` today: a
//! change to the ABI without regenerating it fails here. `DNNCTL_WRITE_HEADER=1` rewrites it.

use std::path::Path;

#[test]
fn the_committed_header_is_the_generated_one() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen")
        .write(&mut generated);
    let header = dir.join("include/dnnctl.h");
    if std::env::var_os("DNNCTL_WRITE_HEADER").is_some() {
        std::fs::write(&header, &generated).expect("writing the header");
    }
    let committed = std::fs::read(&header).unwrap_or_default();
    assert!(
        committed == generated,
        "{} is stale: regenerate it with `DNNCTL_WRITE_HEADER=1 cargo test --release \
         --workspace --features \"$INTEROP\" --test integration -- header` and commit it",
        header.display()
    );
}
