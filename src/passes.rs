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
    /// Each particle's list of partners closer than the contact distance plus the skin.
    Neighbours,
    /// Contact forces and torques, gathered per particle, with the tangential history.
    Contacts,
    /// Gas (every `gas.every` steps): each particle's volume into its cells.
    GasDeposit,
    /// Gas: void fraction per cell.
    GasFields,
    /// Gas: each particle's drag coefficient, kept for its drag and deposited into its cells
    /// as the drag the gas feels.
    GasBeta,
    /// Gas: the drag-implicit predictor and conductance on every face.
    GasPredict,
    /// Gas: the pressure equation's coefficients and right-hand side.
    GasRhs,
    /// Gas: SOR sweeps of the pressure equation.
    GasSolve,
    /// Gas: the corrected velocity on every face.
    GasCorrect,
    /// Gas: what particles read, per cell.
    GasCells,
    /// Gas: what each particle reads until the next update.
    GasDrag,
    /// Gas (every step): the gas force added to the contact force.
    GasForce,
    /// Newton for translation and rotation.
    Integrate,
}

/// One gas update and the gas force, between contacts and integrate (the update passes
/// act only every `gas.every` steps).
pub const GAS: [Pass; 10] = [
    Pass::GasDeposit,
    Pass::GasFields,
    Pass::GasBeta,
    Pass::GasPredict,
    Pass::GasRhs,
    Pass::GasSolve,
    Pass::GasCorrect,
    Pass::GasCells,
    Pass::GasDrag,
    Pass::GasForce,
];

/// The neighbour-list build. It runs before a step whenever some particle has moved more
/// than half the skin since the last build (the integrate pass tracks that), so every pair in
/// contact is in the lists.
pub const BUILD: [Pass; 5] = [
    Pass::Count,
    Pass::Scan,
    Pass::Scatter,
    Pass::SortCells,
    Pass::Neighbours,
];

/// One DEM step.
pub const STEP: [Pass; 2] = [Pass::Contacts, Pass::Integrate];

/// Every pass, in the order a step that rebuilds the lists runs them.
pub const ALL: [Pass; 7] = [
    Pass::Count,
    Pass::Scan,
    Pass::Scatter,
    Pass::SortCells,
    Pass::Neighbours,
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
            Pass::Neighbours => "neighbours",
            Pass::Contacts => "contacts",
            Pass::GasDeposit => "gas_deposit",
            Pass::GasFields => "gas_fields",
            Pass::GasBeta => "gas_beta",
            Pass::GasPredict => "gas_predict",
            Pass::GasRhs => "gas_rhs",
            Pass::GasSolve => "gas_solve",
            Pass::GasCorrect => "gas_correct",
            Pass::GasCells => "gas_cells",
            Pass::GasDrag => "gas_drag",
            Pass::GasForce => "gas_force",
            Pass::Integrate => "integrate",
        }
    }
}
