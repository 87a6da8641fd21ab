//! The CPU engine's particles as a structure of arrays: each of a [`Particle`]'s ten words a
//! contiguous array, so that a pass can load the same word of several particles at once into
//! the lanes of one register (integrate.rs). The GPU keeps the array of structs; a read-back,
//! a checkpoint and a restore convert, word for word (the same bits either way).

use super::shared::Shared;
use crate::common::layout::Particle;
use std::ops::Range;

/// One of a particle's words, in [`Particle`]'s order: the index of its array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(usize)]
pub enum Word {
    X,
    Z,
    Vx,
    Vz,
    Angle,
    Omega,
    Radius,
    /// The species' index, as the bits of an f32.
    Species,
    XLo,
    ZLo,
}

/// Words a particle has.
pub const WORDS: usize = 10;

/// A bed's particles, word by word: word `w` of particle `i` at `data[w * n + i]` (one
/// allocation, so that one bounds check covers every word of a particle).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    n: usize,
    data: Vec<f32>,
}

impl Particles {
    pub fn new(particles: &[Particle]) -> Particles {
        let n = particles.len();
        let mut s = Particles {
            n,
            data: vec![0.0; WORDS * n],
        };
        for (i, q) in particles.iter().enumerate() {
            s.set(i, q);
        }
        s
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Every particle as a struct.
    pub fn to_vec(&self) -> Vec<Particle> {
        (0..self.n).map(|i| self.get(i)).collect()
    }

    /// The particles `range` as structs, in order.
    pub fn iter(&self, range: Range<usize>) -> impl Iterator<Item = Particle> + '_ {
        assert!(range.end <= self.n);
        range.map(|i| self.get(i))
    }

    /// Word `w` of every particle.
    #[inline(always)]
    pub fn word(&self, w: Word) -> &[f32] {
        let w = w as usize;
        &self.data[w * self.n..(w + 1) * self.n]
    }

    /// Particle `i`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Particle {
        assert!(i < self.n);
        // SAFETY: i < n, and data holds WORDS · n words
        unsafe { read(self.data.as_ptr(), self.n, i) }
    }

    /// Particle `i`'s centre's high part (x, z), m.
    #[inline(always)]
    pub fn pos(&self, i: usize) -> [f32; 2] {
        assert!(i < self.n);
        let n = self.n;
        // SAFETY: i < n
        unsafe { [*self.data.get_unchecked(i), *self.data.get_unchecked(n + i)] }
    }

    /// Particle `i`'s radius, m.
    #[inline(always)]
    pub fn radius(&self, i: usize) -> f32 {
        self.word(Word::Radius)[i]
    }

    /// Runs `f` on the particles as structs, then keeps what it left (for a caller that
    /// changes particles by hand: a test, a tool).
    pub fn edit<R>(&mut self, f: impl FnOnce(&mut [Particle]) -> R) -> R {
        let mut v = self.to_vec();
        let r = f(&mut v);
        *self = Particles::new(&v);
        r
    }

    pub fn set(&mut self, i: usize, q: &Particle) {
        assert!(i < self.n);
        // SAFETY: i < n, and data holds WORDS · n words
        unsafe { write(self.data.as_mut_ptr(), self.n, i, q) }
    }
}

/// No particles (what a pass that reads none is given).
pub static NONE: Particles = Particles {
    n: 0,
    data: Vec::new(),
};

impl From<&[Particle]> for Particles {
    fn from(p: &[Particle]) -> Particles {
        Particles::new(p)
    }
}

/// Particle `i` of a bed of `n` at `data`.
///
/// # Safety
/// `data` holds `WORDS * n` words and `i < n`.
#[inline(always)]
unsafe fn read(data: *const f32, n: usize, i: usize) -> Particle {
    let w = |k: usize| *data.add(k * n + i);
    Particle {
        pos: [w(0), w(1)],
        vel: [w(2), w(3)],
        angle: w(4),
        omega: w(5),
        radius: w(6),
        species: w(7).to_bits(),
        pos_lo: [w(8), w(9)],
    }
}

/// Writes particle `i` of a bed of `n` at `data`.
///
/// # Safety
/// As [`read`], and nothing else reads or writes particle `i` meanwhile.
#[inline(always)]
unsafe fn write(data: *mut f32, n: usize, i: usize, q: &Particle) {
    let words = [
        q.pos[0],
        q.pos[1],
        q.vel[0],
        q.vel[1],
        q.angle,
        q.omega,
        q.radius,
        f32::from_bits(q.species),
        q.pos_lo[0],
        q.pos_lo[1],
    ];
    for (k, v) in words.into_iter().enumerate() {
        *data.add(k * n + i) = v;
    }
}

/// The particles shared by the threads of a step, under the barriers' discipline (as
/// [`Shared`]): between two barriers a thread writes only particles no other reads or writes.
pub struct SharedParticles {
    whole: *const Particles,
    data: Shared<f32>,
    n: usize,
}

// SAFETY: as Shared's
unsafe impl Send for SharedParticles {}
unsafe impl Sync for SharedParticles {}

impl SharedParticles {
    pub fn new(p: &mut Particles) -> SharedParticles {
        let n = p.n;
        let data = Shared::new(&mut p.data);
        SharedParticles { whole: p, data, n }
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// # Safety
    /// No thread writes any particle until the next barrier.
    pub unsafe fn all(&self) -> &Particles {
        &*self.whole
    }

    /// Particle `i`.
    ///
    /// # Safety
    /// No other thread writes particle `i` until the next barrier.
    #[inline(always)]
    pub unsafe fn get(&self, i: usize) -> Particle {
        assert!(i < self.n);
        read(self.data.ptr(), self.n, i)
    }

    /// # Safety
    /// Only this thread touches particle `i` until the next barrier.
    #[inline(always)]
    pub unsafe fn set(&self, i: usize, q: &Particle) {
        assert!(i < self.n);
        write(self.data.ptr(), self.n, i, q)
    }

    /// Where word `w` of particle `i` lies (the words of the particles after it follow).
    pub fn word_ptr(&self, w: Word, i: usize) -> *mut f32 {
        assert!(i <= self.n);
        // SAFETY: within the allocation (or one past a word's array)
        unsafe { self.data.ptr().add(w as usize * self.n + i) }
    }
}
