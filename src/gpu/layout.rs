//! Test support: a kernel's `#[repr(C)]` parameter struct must mirror the shader's `Params`
//! struct field by field (names, offsets, size), checked through naga's layout of the WGSL.

/// Asserts that the struct `Params` of the WGSL `source` has exactly the members `fields`
/// (name, byte offset), in order, and `size` bytes.
pub fn check_mirrors_wgsl(source: &str, size: usize, fields: &[(&str, usize)]) {
    check_struct_mirrors_wgsl(source, "Params", size, fields)
}

/// As [`check_mirrors_wgsl`] for the WGSL struct `name` (a storage record).
pub fn check_struct_mirrors_wgsl(source: &str, name: &str, size: usize, fields: &[(&str, usize)]) {
    let module = naga::front::wgsl::parse_str(source).expect("shader parses");
    let mut layouter = naga::proc::Layouter::default();
    layouter
        .update(module.to_ctx())
        .expect("shader types have a layout");
    let (handle, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("the shader declares struct {name}"));
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        panic!("{name} is not a struct");
    };
    let wgsl: Vec<(String, usize)> = members
        .iter()
        .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
        .collect();
    let rust: Vec<(String, usize)> = fields.iter().map(|(n, o)| (n.to_string(), *o)).collect();
    assert_eq!(
        rust, wgsl,
        "fields (name, offset) of the Rust params vs the WGSL Params"
    );
    assert_eq!(
        size, *span as usize,
        "size of the Rust params vs the WGSL Params"
    );
    assert_eq!(layouter[handle].size as usize, size);
}

/// `assert_mirrors_wgsl!(RustParams, include_str!("../../shaders/x.wgsl"), [field, ...])`.
macro_rules! assert_mirrors_wgsl {
    ($ty:ty, $src:expr, [$($field:ident),* $(,)?]) => {
        $crate::gpu::layout::check_mirrors_wgsl(
            $src,
            std::mem::size_of::<$ty>(),
            &[$((stringify!($field), std::mem::offset_of!($ty, $field))),*],
        )
    };
}
pub(crate) use assert_mirrors_wgsl;

/// `assert_struct_mirrors_wgsl!(RustRecord, "WgslName", include_str!(...), [field, ...])`.
macro_rules! assert_struct_mirrors_wgsl {
    ($ty:ty, $name:expr, $src:expr, [$($field:ident),* $(,)?]) => {
        $crate::gpu::layout::check_struct_mirrors_wgsl(
            $src,
            $name,
            std::mem::size_of::<$ty>(),
            &[$((stringify!($field), std::mem::offset_of!($ty, $field))),*],
        )
    };
}
pub(crate) use assert_struct_mirrors_wgsl;
