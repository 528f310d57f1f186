//! The named choices of a body (case fields `bodies[].shape`, `free`, `pressure_form`,
//! `pressure_reference`, `tail_ghosts`, `coupling`): the case schema names them, the body
//! carries them.

use serde::{Deserialize, Serialize};

/// The outline of a body.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// NACA0012, chord = `length` (model.md).
    Naca0012,
    /// A rectangle `length` long and `thickness` thick (a thin plate).
    Plate,
}

/// A rigid degree of freedom of a body's reference frame.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Dof {
    /// Surge: x of the head (Sun et al. 2018, Approach 2).
    X,
    /// Heave: y of the head.
    Y,
    /// Yaw: the heading, turning about the centroid of the deformed body (model.md eq. 23 with
    /// the deformation's angular momentum). With yaw free, `x` and `y` (free or held) are the
    /// centroid's rather than the head's.
    Yaw,
}

/// The form of eq. 10 in a body's pressure force (`bodies.pressure_form`).
///
/// Eq. 10's tensile switch gives an interior fluid particle in tension the difference form
/// −(p_g − p_i), whose share against the ghosts is only O(h ∇p): the particle's own pressure,
/// which is what presses on the body, sits in its self term p_i Σ_j ∇W_ij V_j and cancels
/// against its fluid neighbours. Summed with the particle's own form, the body does not feel
/// the pressure wherever the fluid next to it is in tension. Measured (`scheme::tests`, the
/// fish at t = 0 in a linear field p0 + G x): Fx/(−G A) 0.994 / 0.995 at p0 = ±3 kPa with `sum`;
/// 0.994 at +3 kPa but −0.497 at −3 kPa with `fluid`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PressureForm {
    /// The sum form −[(p_g − p̂) + (p_i − p̂)] for every pair: the discrete −∮ (p − p̂) n dS.
    Sum,
    /// The form the fluid particle itself takes in the momentum equation (the default before
    /// commit a68f5ab).
    Fluid,
}

/// The pressure a body's force is summed over (`bodies.pressure_reference`).
///
/// A uniform pressure exerts no force on a closed body, and the hydrostatic one ρ0 g·x exactly
/// the buoyancy −ρ0 g A (divergence theorem), neither any torque about its centroid r_c; eq. 20's
/// sum over fluid–ghost pairs does not reproduce that with disordered particles. Measured at
/// L/Δx = 25: a uniform 1 Pa pushes the swimming fish back by 0.019 N/m (column
/// `fx_per_pa`), so the ≈ 400 Pa the closed tank's mean pressure drifts to over ten periods
/// (c0 = 10 m/s; 1.3 kPa at c0 = 40) was a drag of 7.6 N/m (22 N/m) — more than the fish's
/// friction drag; at rest at 0.74 m depth the raw sum gives 1.31 of the buoyancy and pushes the
/// fish back by 0.69 of it. The fluid's own equations are not changed.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PressureReference {
    /// Sum eq. 20 over p − p̂, p̂(x) = a + ρ0 g·(x − r_c) with a the volume-weighted mean of
    /// p − ρ0 g·(x − r_c) over the fluid round the body (its frame box grown by 2h), and add
    /// p̂'s exact force −A ρ0 g and power A ρ0 g·v_c. For a body with fluid all round it (the
    /// fish); a body wetted on one side only needs `none` (a plate holding a water column reads
    /// fx ≈ 0 and fy = ρ0 g A with `ambient`: `tests/walls.rs`, the held gate).
    Ambient,
    /// Sum eq. 20 over the pressure as it is (a gate or a wall-like body with fluid on one side:
    /// the held gate's thrust is within 0.5 % of ½ ρ0 g h²).
    None,
}

/// What fluid behind a cut body's tail sees of the per-side ghost layers (`bodies.tail_ghosts`).
///
/// Each side's layers reach past the midline and the other face where the body is thinner than
/// the kernel, so a fluid particle behind the tail whose pair segment passes the tail on the
/// other side would count both them and the fluid of the other side they overlap.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TailGhosts {
    /// Fluid behind the tail sees no per-side ghost (a hole in its kernel support where they
    /// lie); its pairs with fluid ahead of the tail are cut where the segment crosses the
    /// midline at x ≤ L.
    Hidden,
    /// Fluid behind the tail takes a side from its own position, above or below the midline's
    /// tangent at the tail, and sees that side's ghosts and fluid only ahead of the tail (pairs
    /// behind the tail are never cut): a full support, as the fluid beside the body has.
    OwnSide,
}

/// Where a cut body's thin-body treatment lies (`bodies.thin_body_layout`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ThinBodyLayout {
    /// The cut starts where the body gets thinner than the kernel support 2h (at the thickest
    /// section or aft of it), so it moves with Δx (0.30, 0.665, 0.855 L at L/Δx 25, 50, 100 for
    /// NACA0012); the ghost columns lie on the fill's lattice s = (i + ½)Δx, the last Δx/2 short
    /// of the tail tip.
    Kernel,
    /// The same body at every resolution: the cut starts at the thickest section (0.30 L); the
    /// ghost columns run from the fill's lattice at the cut to the tail tip, evenly spaced as
    /// near Δx as fits, and the tip column is one ghost on the midline, seen from both sides
    /// and by the fluid behind the tail.
    Fixed,
}

/// Coupling of a body's free degrees of freedom to its ghosts' pressure (`bodies.coupling`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Coupling {
    /// The ghosts' pressure from the acceleration of the stage before.
    Explicit,
    /// The body's accelerations solved with the ghosts' pressure's dependence on them.
    Implicit,
}
