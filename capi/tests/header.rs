//! `include/homview.h` is what cbindgen makes of `capi/src/lib.rs` today: the checked-in
//! header can never fall behind the code. `HOMVIEW_WRITE_HEADER=1` rewrites it.

use std::path::Path;

#[test]
fn the_checked_in_header_is_generated_from_the_code() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).unwrap();
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen")
        .write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let header = crate_dir.join("../include/homview.h");
    if std::env::var("HOMVIEW_WRITE_HEADER").is_ok_and(|v| v == "1") {
        std::fs::write(&header, &generated).unwrap();
    }
    let current = std::fs::read_to_string(&header).unwrap_or_default();
    assert!(
        current == generated,
        "include/homview.h is not what capi/src/lib.rs generates: run \
         HOMVIEW_WRITE_HEADER=1 cargo test --release -p homview-capi --test header"
    );
    for name in [
        "hv_engine_open",
        "hv_tracker_step",
        "hv_tracker_rows",
        "hv_last_error",
        "HV_BGR",
    ] {
        assert!(current.contains(name), "{name} missing from the header");
    }
}
