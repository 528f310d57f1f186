//! One unit per term of the δ+-SPH model (model.md; Sun et al. 2017, CMAME 315:25). Each
//! function's doc gives its formula, units and source; `scheme.rs` calls them in order; the pair machinery they run on is `pairs`.

pub mod continuity;
pub mod eos;
pub mod momentum;
pub mod renormalisation;
pub mod shifting;
pub mod vorticity;
pub mod wall;
