//! The step as data: the list of passes both backends run, in order.

/// One compute pass. Each has a shader `shaders/<name>.wgsl` and a CPU mirror
/// `src/cpu/<name>.rs` of the same name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Pass {
    /// Cell index of each particle and the particle count of each cell.
    Count,
    /// Exclusive prefix sum of the cell counts: where each cell's run of ids starts.
    Scan,
    /// Each particle's id into its cell's run.
    Scatter,
    /// Ids within each cell in ascending order, so that every later sum has a fixed order.
    SortCells,
    /// Contact forces and torques, gathered per particle, with the tangential history.
    Contacts,
    /// Newton for translation and rotation.
    Integrate,
}

/// One DEM step.
pub const STEP: [Pass; 6] = [
    Pass::Count,
    Pass::Scan,
    Pass::Scatter,
    Pass::SortCells,
    Pass::Contacts,
    Pass::Integrate,
];

impl Pass {
    pub fn name(self) -> &'static str {
        match self {
            Pass::Count => "count",
            Pass::Scan => "scan",
            Pass::Scatter => "scatter",
            Pass::SortCells => "sort_cells",
            Pass::Contacts => "contacts",
            Pass::Integrate => "integrate",
        }
    }
}
