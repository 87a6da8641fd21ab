//! What a scenario's fields give: the species' counts, the largest diameter, the gas grid,
//! masses and time scales, the contact law's damping, the species' colours.

use super::*;

impl Scenario {
    /// Particles per species: the fractions rounded, the remainder given to the largest fraction.
    pub fn species_counts(&self) -> Vec<u32> {
        let n = self.particles.count as f64;
        let mut counts: Vec<u32> = self
            .species
            .iter()
            .map(|s| (s.fraction * n).round() as u32)
            .collect();
        let total: i64 = counts.iter().map(|&c| c as i64).sum();
        let diff = self.particles.count as i64 - total;
        if let Some(k) = (0..self.species.len()).max_by(|&a, &b| {
            self.species[a]
                .fraction
                .total_cmp(&self.species[b].fraction)
        }) {
            counts[k] = (counts[k] as i64 + diff).max(0) as u32;
        }
        counts
    }

    /// Index of the tracer's species: the named one, or the densest.
    pub fn tracer_species(&self, tracer: &Tracer) -> usize {
        match &tracer.species {
            Some(name) => self
                .species
                .iter()
                .position(|s| &s.name == name)
                .unwrap_or(0),
            None => self.densest_species(),
        }
    }

    /// Largest particle diameter, m.
    pub fn d_max(&self) -> f64 {
        self.species.iter().map(|x| x.diameter).fold(0.0, f64::max)
    }

    /// The gas cell's side asked for: `gas.cell_size`, else 4 × the largest diameter, m (the
    /// grid then takes as many whole cells across the container as come nearest to it).
    pub fn gas_cell(&self) -> f64 {
        self.gas.cell_size.unwrap_or(4.0 * self.d_max())
    }

    /// The gas grid's columns and rows: the whole numbers of cells (at least 1) nearest to the
    /// container's width and height over [`Scenario::gas_cell`].
    pub fn gas_grid(&self) -> (f64, f64) {
        let h = self.gas_cell();
        let whole = |l: f64| (l / h).round().max(1.0);
        (whole(self.container.width), whole(self.container.height))
    }

    pub fn densest_species(&self) -> usize {
        (0..self.species.len())
            .max_by(|&a, &b| self.species[a].density.total_cmp(&self.species[b].density))
            .unwrap_or(0)
    }

    pub fn lightest_species(&self) -> usize {
        (0..self.species.len())
            .min_by(|&a, &b| self.species[a].density.total_cmp(&self.species[b].density))
            .unwrap_or(0)
    }

    /// Mass of one particle of species k, kg.
    pub fn mass(&self, k: usize) -> f64 {
        let s = &self.species[k];
        s.density * std::f64::consts::PI / 6.0 * s.diameter.powi(3)
    }

    /// √(m_min/K_max), s: the time scale of eq 35.
    pub fn time_scale(&self) -> f64 {
        let m_min = (0..self.species.len())
            .map(|k| self.mass(k))
            .fold(f64::INFINITY, f64::min);
        let laws = [&self.contact.particle, &self.contact.wall];
        let k_max = laws.iter().map(|l| l.k_n.max(l.k_t)).fold(0.0, f64::max);
        (m_min / k_max).sqrt()
    }

    /// The shortest contact time over particle–particle and particle–wall pairs, s.
    pub fn contact_time_min(&self) -> f64 {
        let mut t = f64::INFINITY;
        for a in 0..self.species.len() {
            for b in 0..self.species.len() {
                let (ma, mb) = (self.mass(a), self.mass(b));
                t = t.min(self.contact.particle.contact_time(ma * mb / (ma + mb)));
            }
            t = t.min(self.contact.wall.contact_time(self.mass(a)));
        }
        t
    }
}

impl ContactLaw {
    /// γ, from whichever of restitution and damping ratio is given.
    pub fn gamma(&self) -> f64 {
        match (self.damping_ratio, self.restitution) {
            (Some(g), _) => g,
            (None, Some(e)) => damping_ratio_from_restitution(e),
            (None, None) => 0.0,
        }
    }

    /// δ_R, given or from the Poisson ratio (ν = 0.3 when neither is given).
    pub fn delta_r(&self) -> f64 {
        match self.delta_r {
            Some(d) => d,
            None => {
                let nu = self.poisson_ratio.unwrap_or(0.3);
                self.friction * (2.0 - nu) / (2.0 * (1.0 - nu))
            }
        }
    }

    /// Contact time t_c = π/(ω₀√(1−γ²)) for reduced mass m, s.
    pub fn contact_time(&self, m: f64) -> f64 {
        let g = self.gamma();
        let w0 = (self.k_n / m).sqrt();
        std::f64::consts::PI / (w0 * (1.0 - g * g).sqrt())
    }
}

/// γ = −ln e/√(π² + ln² e).
pub fn damping_ratio_from_restitution(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// e = exp(−πγ/√(1−γ²)).
pub fn restitution_from_damping_ratio(g: f64) -> f64 {
    (-std::f64::consts::PI * g / (1.0 - g * g).sqrt()).exp()
}

/// "#rrggbb" → [r, g, b].
pub fn parse_colour(s: &str) -> Option<[u8; 3]> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 || !h.chars().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    let b = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok();
    Some([b(0)?, b(2)?, b(4)?])
}
