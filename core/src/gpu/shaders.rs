//! The WGSL sources: `shaders/shared.wgsl` (records shared by every pass) prepended to each
//! pass's own file. Parsed and validated with naga without a device.

/// The shared records and helpers.
pub const SHARED: &str = include_str!("../../shaders/shared.wgsl");

/// The gas passes' records and helpers (prepended after SHARED to the gas shaders).
pub const GAS_SHARED: &str = include_str!("../../shaders/gas_shared.wgsl");

/// Every shader file by pass name, in the order a step runs them.
pub const SHADERS: [(&str, &str); 18] = [
    ("begin_step", include_str!("../../shaders/begin_step.wgsl")),
    ("count", include_str!("../../shaders/count.wgsl")),
    ("scan", include_str!("../../shaders/scan.wgsl")),
    ("scatter", include_str!("../../shaders/scatter.wgsl")),
    ("sort_cells", include_str!("../../shaders/sort_cells.wgsl")),
    ("neighbours", include_str!("../../shaders/neighbours.wgsl")),
    ("contacts", include_str!("../../shaders/contacts.wgsl")),
    (
        "gas_deposit",
        include_str!("../../shaders/gas_deposit.wgsl"),
    ),
    ("gas_fields", include_str!("../../shaders/gas_fields.wgsl")),
    ("gas_beta", include_str!("../../shaders/gas_beta.wgsl")),
    (
        "gas_predict",
        include_str!("../../shaders/gas_predict.wgsl"),
    ),
    ("gas_rhs", include_str!("../../shaders/gas_rhs.wgsl")),
    ("gas_solve", include_str!("../../shaders/gas_solve.wgsl")),
    (
        "gas_correct",
        include_str!("../../shaders/gas_correct.wgsl"),
    ),
    ("gas_cells", include_str!("../../shaders/gas_cells.wgsl")),
    ("gas_drag", include_str!("../../shaders/gas_drag.wgsl")),
    ("gas_force", include_str!("../../shaders/gas_force.wgsl")),
    ("integrate", include_str!("../../shaders/integrate.wgsl")),
];

/// The full source of a shader: the shared records, then the pass.
pub fn source(name: &str) -> String {
    let pass = SHADERS
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("no shader named {name}"))
        .1;
    if name.starts_with("gas_") {
        format!("{SHARED}\n{GAS_SHARED}\n{pass}")
    } else {
        format!("{SHARED}\n{pass}")
    }
}

/// Parses and validates one shader with naga; the error names the shader and says why.
pub fn validate(name: &str, src: &str) -> Result<naga::Module, String> {
    let module = naga::front::wgsl::parse_str(src)
        .map_err(|e| format!("{name}.wgsl: {}", e.emit_to_string(src)))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| format!("{name}.wgsl: {}", e.emit_to_string(src)))?;
    Ok(module)
}

/// Size and member offsets of a struct as naga lays it out.
pub fn struct_layout(module: &naga::Module, name: &str) -> Option<(u32, Vec<(String, u32)>)> {
    module
        .types
        .iter()
        .find_map(|(_, ty)| match (&ty.name, &ty.inner) {
            (Some(n), naga::TypeInner::Struct { members, span }) if n == name => Some((
                *span,
                members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect(),
            )),
            _ => None,
        })
}
