//! deltafish: a self-propelled swimming fish computed with δ+-SPH (Sun, Colagrossi & Zhang
//! 2018, TAML 8:115), watched live in the Rerun viewer.
//!
//! The model is `docs/model.md`, whose equation numbers the code cites ("model.md eq. 10");
//! each term lives in [`terms`], [`scheme`] orders them, [`integrator`] steps them, [`run`]
//! drives a case and feeds the sinks ([`output::Sink`]). The map of the code is
//! `docs/architecture.md`.

pub mod bench;
pub mod body;
pub mod case;
pub mod check;
pub mod diagnostics;
pub mod domain;
pub mod exact;
pub mod explain;
pub mod guard;
pub mod integrator;
pub mod kernel;
pub mod math;
pub mod output;
pub mod pairs;
pub mod particles;
pub mod refine;
pub mod run;
pub mod scheme;
pub mod setup;
pub mod signals;
pub mod terms;
pub mod timestep;

pub use math::{M2, V2};

/// The crate version, written into run records.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
