//! The step as data: [`PLAN`], every pass in order with the gate that decides whether it runs;
//! every executor (the serial CPU step, the CPU team, the GPU) iterates it.

/// One compute pass. Each has a shader `shaders/<name>.wgsl` and a CPU mirror of the same
/// name: `src/cpu/<name>.rs` for the list build, contacts and integrate, the function
/// `<name>` in `src/cpu/gas/<name without gas_>.rs` for the gas passes (gas_deposit in
/// src/cpu/gas/deposit.rs, …). `tests/gpu.rs` checks each shader against its mirror in
/// the test `<name>_matches_its_shader`.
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

/// What decides whether a pass runs in a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gate {
    /// Every step.
    Always,
    /// Steps that rebuild the neighbour lists (some particle moved half the skin since the
    /// last build). The CPU decides on the host; on the GPU the begin-step pass decides on the
    /// device, so these passes are always recorded and skip there.
    Rebuild,
    /// With a gas, the steps that update it (every `gas.every`-th, [`gas_update_due`]).
    GasUpdate,
    /// With a gas, every step.
    Gas,
}

/// The step, once: every pass in the order it runs, with its gate. Every executor iterates
/// this table (the serial CPU step, the CPU team, the GPU's recording); none spells the order
/// out again.
pub const PLAN: [(Pass, Gate); 17] = [
    (Pass::Count, Gate::Rebuild),
    (Pass::Scan, Gate::Rebuild),
    (Pass::Scatter, Gate::Rebuild),
    (Pass::SortCells, Gate::Rebuild),
    (Pass::Neighbours, Gate::Rebuild),
    (Pass::Contacts, Gate::Always),
    (Pass::GasDeposit, Gate::GasUpdate),
    (Pass::GasFields, Gate::GasUpdate),
    (Pass::GasBeta, Gate::GasUpdate),
    (Pass::GasPredict, Gate::GasUpdate),
    (Pass::GasRhs, Gate::GasUpdate),
    (Pass::GasSolve, Gate::GasUpdate),
    (Pass::GasCorrect, Gate::GasUpdate),
    (Pass::GasCells, Gate::GasUpdate),
    (Pass::GasDrag, Gate::GasUpdate),
    (Pass::GasForce, Gate::Gas),
    (Pass::Integrate, Gate::Always),
];

/// What the gates of one step are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    /// The lists are rebuilt (a GPU records the rebuild passes in any case: `true`).
    pub rebuild: bool,
    /// The scenario has a gas.
    pub gas: bool,
    /// This step updates the gas.
    pub gas_update: bool,
}

impl Gate {
    pub fn open(self, s: Step) -> bool {
        match self {
            Gate::Always => true,
            Gate::Rebuild => s.rebuild,
            Gate::GasUpdate => s.gas && s.gas_update,
            Gate::Gas => s.gas,
        }
    }
}

/// The passes of one step, in order.
pub fn plan(s: Step) -> impl Iterator<Item = Pass> {
    PLAN.into_iter()
        .filter(move |(_, gate)| gate.open(s))
        .map(|(p, _)| p)
}

/// The passes a gate opens, in plan order.
pub fn gated(gate: Gate) -> Vec<Pass> {
    PLAN.iter()
        .filter(|(_, g)| *g == gate)
        .map(|(p, _)| *p)
        .collect()
}

/// Whether the step that starts with `steps` steps taken updates a gas updated every `every`
/// steps (the first step does).
pub fn gas_update_due(steps: u64, every: u32) -> bool {
    steps.is_multiple_of(every.max(1) as u64)
}

/// The gas passes in plan order: an update, then the force on the particles.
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

/// The list build, in plan order (the passes gated by [`Gate::Rebuild`]).
pub const BUILD: [Pass; 5] = [
    Pass::Count,
    Pass::Scan,
    Pass::Scatter,
    Pass::SortCells,
    Pass::Neighbours,
];

/// The passes of a step in vacuum that rebuilds: the plan without the gas.
pub const DEM: [Pass; 7] = [
    Pass::Count,
    Pass::Scan,
    Pass::Scatter,
    Pass::SortCells,
    Pass::Neighbours,
    Pass::Contacts,
    Pass::Integrate,
];

impl Pass {
    /// Whether the pass is part of a gas update (gated by [`Gate::GasUpdate`]).
    pub fn updates_gas(self) -> bool {
        PLAN.iter().any(|&(p, g)| p == self && g == Gate::GasUpdate)
    }

    /// Whether the pass is one of the gas's ([`GAS`]: an update's or the force's).
    pub fn is_gas(self) -> bool {
        GAS.contains(&self)
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_named_lists_are_the_plan_s() {
        assert_eq!(gated(Gate::Rebuild), BUILD.to_vec());
        let mut gas = gated(Gate::GasUpdate);
        gas.extend(gated(Gate::Gas));
        assert_eq!(gas, GAS.to_vec());
        let dem: Vec<Pass> = plan(Step {
            rebuild: true,
            gas: false,
            gas_update: true,
        })
        .collect();
        assert_eq!(dem, DEM.to_vec());
        let all: Vec<Pass> = plan(Step {
            rebuild: true,
            gas: true,
            gas_update: true,
        })
        .collect();
        assert_eq!(all.len(), PLAN.len());
    }
}
