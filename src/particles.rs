//! Particle storage: a structure of arrays. Fluid particles come first (indices 0..n_fluid),
//! then the fixed ghost particles of walls and bodies.

use crate::{M2, V2};
use serde::{Deserialize, Serialize};

/// What a particle is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum Kind {
    Fluid = 0,
    /// Fixed ghost particle of a wall (model.md eq. 19).
    Wall = 1,
    /// Ghost particle of a moving body.
    Body = 2,
}

/// Free-surface class from λ (model.md eq. 15). The numbers are the class ids of the recording's
/// annotation context (recording.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[repr(u8)]
pub enum SurfaceClass {
    #[default]
    Interior = 0,
    NearSurface = 1,
    FreeSurface = 2,
}

/// A fluid particle's part in adaptive particle refinement (`refine`; docs/model.md,
/// "Refinement"). Without refinement every particle is active and `Particles::role` is empty.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[repr(u8)]
pub enum Role {
    /// Integrated by its level's equations.
    #[default]
    Active = 0,
    /// A coarse particle under a finer level: its ρ and u are interpolated from the finer
    /// level, it moves with that u and is shifted with its own level.
    Shadow = 1,
    /// A fine particle in the guard band outside its level's box: ρ and u interpolated from the
    /// coarser level, moved with that u, never shifted.
    Band = 2,
}

/// All particles of a run.
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// Number of fluid particles; they occupy indices 0..n_fluid.
    pub n_fluid: usize,
    /// Stable identity of each particle (its index at creation), kept through reordering.
    pub id: Vec<u32>,
    pub kind: Vec<Kind>,
    /// Body index for `Kind::Body` ghosts (else 0).
    pub body: Vec<u16>,
    /// Wall condition of ghost particles: true = no-slip, false = free-slip.
    pub no_slip: Vec<bool>,
    /// Position (m).
    pub x: Vec<V2>,
    /// Velocity (m/s). For ghosts: the wall's own velocity.
    pub u: Vec<V2>,
    /// Density (kg/m³).
    pub rho: Vec<f64>,
    /// Pressure (Pa).
    pub p: Vec<f64>,
    /// Mass (kg per metre of span), ρ0 Δx².
    pub m: Vec<f64>,
    /// Ghost velocity used in the viscous term (no-slip: 2u_g − ũ_g).
    pub u_visc: Vec<V2>,
    /// Ghost acceleration (m/s²), for the pressure extrapolation.
    pub a_ghost: Vec<V2>,
    /// Smallest eigenvalue λ of the renormalisation matrix B (fluid; 1 for ghosts).
    pub lambda: Vec<f64>,
    /// L = B⁻¹ where well conditioned, else I.
    pub l: Vec<M2>,
    pub class: Vec<SurfaceClass>,
    /// Outward unit normal n = −∇λ/|∇λ| (zero where undefined).
    pub normal: Vec<V2>,
    /// Renormalised density gradient ⟨∇ρ⟩^L (kg/m⁴); for a passive particle, the interpolated
    /// gradient.
    pub grad_rho: Vec<V2>,
    /// Role of each fluid particle under refinement; empty when the run has none (all active).
    pub role: Vec<Role>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Append one particle; fluid particles must all be pushed before any ghost.
    pub fn push(&mut self, kind: Kind, x: V2, u: V2, rho: f64, p: f64, m: f64) {
        if kind == Kind::Fluid {
            assert_eq!(self.n_fluid, self.len(), "fluid particles must precede ghosts");
            self.n_fluid += 1;
        }
        self.id.push(self.x.len() as u32);
        self.kind.push(kind);
        self.body.push(0);
        self.no_slip.push(true);
        self.x.push(x);
        self.u.push(u);
        self.rho.push(rho);
        self.p.push(p);
        self.m.push(m);
        self.u_visc.push(u);
        self.a_ghost.push(V2::zeros());
        self.lambda.push(1.0);
        self.l.push(M2::identity());
        self.class.push(SurfaceClass::Interior);
        self.normal.push(V2::zeros());
        self.grad_rho.push(V2::zeros());
    }

    /// Reorder the fluid particles by `perm` (new index k holds old particle perm[k]).
    pub fn permute_fluid(&mut self, perm: &[usize]) {
        assert_eq!(perm.len(), self.n_fluid);
        fn apply<T: Copy>(v: &mut [T], perm: &[usize]) {
            let old: Vec<T> = v[..perm.len()].to_vec();
            for (k, &o) in perm.iter().enumerate() {
                v[k] = old[o];
            }
        }
        apply(&mut self.id, perm);
        apply(&mut self.x, perm);
        apply(&mut self.u, perm);
        apply(&mut self.rho, perm);
        apply(&mut self.p, perm);
        apply(&mut self.m, perm);
        apply(&mut self.lambda, perm);
        apply(&mut self.l, perm);
        apply(&mut self.class, perm);
        apply(&mut self.normal, perm);
        apply(&mut self.grad_rho, perm);
        if !self.role.is_empty() {
            apply(&mut self.role, perm);
        }
    }

    /// Whether fluid particle i is passive (its values come from another level).
    #[inline]
    pub fn passive(&self, i: usize) -> bool {
        !self.role.is_empty() && self.role[i] != Role::Active
    }
}
