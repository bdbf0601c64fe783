//! Every WGSL file in shaders/ parses and validates with naga.

#[test]
fn every_shader_validates_with_naga() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("shaders/ exists") {
        let path = entry.expect("dir entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let src = std::fs::read_to_string(&path).expect("readable shader");
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {:?}", path.display(), e));
        n += 1;
    }
    assert!(
        n >= 2,
        "expected the pyramid kernels at least, found {n} shaders"
    );
}

/// Workgroup sizes are named, never literals, and the 1-D kernels' size mirrors the Rust
/// constant the dispatches are computed from.
#[test]
fn workgroup_sizes_are_named_and_mirror_the_host() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let decl = format!(
        "const WORKGROUP_SIZE: u32 = {}u;",
        homview::gpu::WORKGROUP_SIZE
    );
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).expect("shaders/ exists") {
        let path = entry.expect("dir entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let src = std::fs::read_to_string(&path).expect("readable shader");
        for line in src.lines().filter(|l| l.contains("@workgroup_size(")) {
            let args = line.split("@workgroup_size(").nth(1).unwrap_or("");
            assert!(
                !args.trim_start().starts_with(|c: char| c.is_ascii_digit()),
                "{}: literal workgroup size in {line:?}",
                path.display()
            );
            if args.contains("WORKGROUP_SIZE") {
                assert!(src.contains(&decl), "{}: expected {decl}", path.display());
                checked += 1;
            }
        }
    }
    assert!(
        checked >= 10,
        "only {checked} entry points use WORKGROUP_SIZE"
    );
}
