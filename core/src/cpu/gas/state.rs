//! The gas grid's state on the CPU, its buffers declared once ([`gas_state!`]): the struct the
//! CPU's gas passes work on, and [`GAS_BUFFERS`], the table the checkpoint, the GPU's buffers
//! (their sizes, bindings, upload and download) and an ensemble's replicas follow.

use super::solve::ColourGrid;
use crate::common::gas::{GasCell, GasParams, DRAG_WORDS};
use std::sync::atomic::{AtomicI32, Ordering::Relaxed};

/// What a gas buffer holds records of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Per {
    Cell,
    XFace,
    ZFace,
    Particle,
}

/// One of the gas state's buffers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GasBuffer {
    /// The CPU state's field, and the checkpoint's section (`gas.NAME`).
    pub name: &'static str,
    /// The shaders' variable.
    pub shader: &'static str,
    /// The device buffer's name (`gas_` and the shaders').
    pub device: &'static str,
    /// What it holds records of, and how many records each.
    pub per: Per,
    pub each: usize,
    /// Bytes a record.
    pub bytes: usize,
}

impl GasBuffer {
    /// Its records for one grid of `g` and `n` particles.
    pub fn records(&self, g: &GasParams, n: usize) -> usize {
        self.each
            * match self.per {
                Per::Cell => g.n_cells(),
                Per::XFace => g.n_xfaces(),
                Per::ZFace => g.n_zfaces(),
                Per::Particle => n,
            }
    }

    /// The buffer of that name.
    pub fn named(name: &str) -> &'static GasBuffer {
        GAS_BUFFERS
            .iter()
            .find(|b| b.name == name)
            .expect("a gas buffer of that name")
    }
}

/// A buffer's record as bytes (native order, as the device and the checkpoint hold it).
pub trait Record: Sized {
    fn to_bytes(v: &[Self]) -> Vec<u8>;
    fn from_bytes(b: &[u8]) -> Vec<Self>;
}

macro_rules! pod_record {
    ($($t:ty),*) => {$(
        impl Record for $t {
            fn to_bytes(v: &[Self]) -> Vec<u8> {
                bytemuck::cast_slice(v).to_vec()
            }
            fn from_bytes(b: &[u8]) -> Vec<Self> {
                bytemuck::pod_collect_to_vec(b)
            }
        }
    )*};
}
pod_record!(f32, [f32; 5], GasCell);

/// The deposits' fixed-point atomics, by value.
impl Record for AtomicI32 {
    fn to_bytes(v: &[Self]) -> Vec<u8> {
        v.iter()
            .flat_map(|a| a.load(Relaxed).to_ne_bytes())
            .collect()
    }
    fn from_bytes(b: &[u8]) -> Vec<Self> {
        let v: Vec<i32> = bytemuck::pod_collect_to_vec(b);
        v.into_iter().map(AtomicI32::new).collect()
    }
}

/// Declares [`GasState`] from its buffers (each: its docs, its field and record type, what it
/// holds records of and how many each, the shaders' name, and how a new grid fills it from
/// its count of records) and its other fields (with their values in a new grid); and with
/// them [`GAS_BUFFERS`], [`GasState::new`], [`GasState::bytes`], [`GasState::set_bytes`].
macro_rules! gas_state {
    (
        buffers { $( $(#[$doc:meta])* $name:ident: $t:ty, $per:ident x $each:expr,
                     $shader:literal, $init:expr; )* }
        others { $( $(#[$odoc:meta])* $oname:ident: $ot:ty = $oinit:expr; )* }
    ) => {
        /// The gas grid's buffers.
        pub struct GasState {
            pub g: GasParams,
            $( $(#[$doc])* pub $name: Vec<$t>, )*
            $( $(#[$odoc])* pub $oname: $ot, )*
        }

        /// The gas state's buffers, in the checkpoint's order.
        pub const GAS_BUFFERS: &[GasBuffer] = &[ $( GasBuffer {
            name: stringify!($name),
            shader: $shader,
            device: concat!("gas_", $shader),
            per: Per::$per,
            each: $each,
            bytes: std::mem::size_of::<$t>(),
        }, )* ];

        impl GasState {
            pub fn new(g: GasParams) -> GasState {
                GasState {
                    g,
                    $( $name: {
                        let n = GasBuffer::named(stringify!($name)).records(&g, 0);
                        let init: fn(usize) -> Vec<$t> = $init;
                        init(n)
                    }, )*
                    $( $oname: $oinit, )*
                }
            }

            /// Buffer `name` of [`GAS_BUFFERS`] as bytes.
            pub fn bytes(&self, name: &str) -> Vec<u8> {
                match name {
                    $( stringify!($name) => Record::to_bytes(&self.$name), )*
                    _ => panic!("no gas buffer {name:?}"),
                }
            }

            /// Puts `bytes` (whole records) in place of buffer `name` of [`GAS_BUFFERS`].
            pub fn set_bytes(&mut self, name: &str, bytes: &[u8]) {
                match name {
                    $( stringify!($name) => self.$name = Record::from_bytes(bytes), )*
                    _ => panic!("no gas buffer {name:?}"),
                }
            }
        }
    };
}

gas_state! {
    buffers {
        /// Deposited volume fraction per cell, fixed point ([`VOLUME_SCALE`]).
        ///
        /// [`VOLUME_SCALE`]: crate::common::gas::VOLUME_SCALE
        vol: AtomicI32, Cell x 1, "vol", |n| (0..n).map(|_| AtomicI32::new(0)).collect();
        /// The particles' drag coefficients deposited per cell ([`DRAG_WORDS`] i32 each: hi and
        /// lo of D, D·v_x, D·v_z; see [`crate::common::gas::cell_drag`]), what the gas predictor
        /// feels.
        drag: AtomicI32, Cell x DRAG_WORDS, "drag", |n| (0..n).map(|_| AtomicI32::new(0)).collect();
        eps: f32, Cell x 1, "eps", |n| vec![1.0; n];
        eps_old: f32, Cell x 1, "eps_old", |n| vec![1.0; n];
        /// Interstitial gas velocity on x-faces ((nx + 1) × nz) and z-faces (nx × (nz + 1)),
        /// m/s.
        ux: f32, XFace x 1, "ux", |n| vec![0.0; n];
        uz: f32, ZFace x 1, "uz", |n| vec![0.0; n];
        /// Predicted superficial flux εû on the faces, m/s.
        fx: f32, XFace x 1, "fx", |n| vec![0.0; n];
        fz: f32, ZFace x 1, "fz", |n| vec![0.0; n];
        /// Face conductance K = ε²/(ρ_gε/Δt_g + β), m³·s/kg.
        kx: f32, XFace x 1, "kx", |n| vec![0.0; n];
        kz: f32, ZFace x 1, "kz", |n| vec![0.0; n];
        /// Pressure per cell (gauge), Pa.
        p: f32, Cell x 1, "p", |n| vec![0.0; n];
        rhs: f32, Cell x 1, "rhs", |n| vec![0.0; n];
        /// Pressure-equation coefficients per cell: [west, east, south, north, diagonal],
        /// 1/(Pa·s).
        coef: [f32; 5], Cell x 1, "coef", |n| vec![[0.0; 5]; n];
        /// What each particle read of the gas at the last update: u (2), ∇p (2), β/(1 − ε)
        /// (empty until the first update).
        at_particles: [f32; 5], Particle x 1, "reads", |_| Vec::new();
        cells: GasCell, Cell x 1, "cells", |n| vec![GasCell { eps: 1.0, ..Default::default() }; n];
    }
    others {
        /// Largest |Σ K(p_nb − p)/h² − rhs| after the last update (the solver's residual), 1/s.
        residual: f32 = 0.0;
        /// Largest |∂ε/∂t + ∇·(εu)| after the last update, from the corrected fluxes, 1/s.
        flux_residual: f32 = 0.0;
        /// Sweeps the last update took.
        sweeps: u32 = 0;
        /// Wall time spent in gas updates so far, s.
        seconds: f64 = 0.0;
        /// Whether ε_old holds a previous update's ε.
        started: bool = false;
        /// The solver's scratch: the pressure equation split by colour.
        by_colour: ColourGrid = ColourGrid::default();
    }
}

impl GasState {
    /// A copy of every buffer (the atomics by value) and of the last update's figures.
    pub fn duplicate(&self) -> GasState {
        let mut c = GasState::new(self.g);
        for b in GAS_BUFFERS {
            c.set_bytes(b.name, &self.bytes(b.name));
        }
        c.residual = self.residual;
        c.flux_residual = self.flux_residual;
        c.sweeps = self.sweeps;
        c.started = self.started;
        c
    }

    /// Cell `c`'s deposited drag, [D, D·v_x, D·v_z] ([`crate::common::gas::cell_drag`]).
    pub fn cell_drag(&self, c: usize) -> [f32; 3] {
        super::drag_of(&self.g, &self.drag, c)
    }
}
