//! Adaptive time step (model.md, "Time integration and time step"):
//! Δt = min(CFL h/(c0 + U_max), 0.125 h²/ν, 0.25 √(h/|f|max)).

use serde::Serialize;

/// Which limit set Δt.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DtLimit {
    Acoustic,
    Viscous,
    Force,
    /// Shortened to land on an output time.
    Output,
}

impl DtLimit {
    pub fn name(self) -> &'static str {
        match self {
            DtLimit::Acoustic => "acoustic",
            DtLimit::Viscous => "viscous",
            DtLimit::Force => "force",
            DtLimit::Output => "output",
        }
    }

    /// The limit of a `name()` (a checkpoint stores it by name).
    pub fn from_name(name: &str) -> Option<DtLimit> {
        [DtLimit::Acoustic, DtLimit::Viscous, DtLimit::Force, DtLimit::Output]
            .into_iter()
            .find(|l| l.name() == name)
    }
}

/// The three limits, (s).
#[allow(clippy::too_many_arguments)]
pub fn stable_dt(cfl: f64, h: f64, c0: f64, u_max: f64, nu: f64, a_max: f64) -> (f64, DtLimit) {
    let ac = cfl * h / (c0 + u_max);
    let visc = if nu > 0.0 { 0.125 * h * h / nu } else { f64::INFINITY };
    let force = if a_max > 0.0 {
        0.25 * (h / a_max).sqrt()
    } else {
        f64::INFINITY
    };
    if ac <= visc && ac <= force {
        (ac, DtLimit::Acoustic)
    } else if visc <= force {
        (visc, DtLimit::Viscous)
    } else {
        (force, DtLimit::Force)
    }
}
