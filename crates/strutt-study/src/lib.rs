//! strutt-study — the application layer: each analysis of a gear train is one function from
//! a validated case to a typed result, with its guards (case size and name, speed range,
//! work estimates) in the library so that every caller — the CLI, the Python package —
//! gets them. Nothing here prints or writes files.
//!
//! - [`batch`]: shards and resume chunks of maps (blocks of rows carrying their serialized
//!   study), merged into the bytes of one run;
//! - [`case`]: the one loader of every case form (`[train]`, `[drive]`, the single mesh's
//!   `[gear]`) into a [`strutt_model::train::GearTrain`];
//! - [`design`]: meshes given by their tooth design (slice model at each mesh's own static
//!   load) and the design study: excitation, K_v, stability headroom, pre-load against one
//!   design variable;
//! - [`modes`]: statics, release loads, modes with modal damping, resonances ranked by their
//!   excitation;
//! - [`floquet`]: multipliers, ρ ± δρ, verdict, instability type and tongue at one speed;
//! - [`map`]: stability over input speed × a mesh phase, a mesh's variation or a spring's
//!   stiffness, boundaries refined;
//! - [`preload`]: the pre-load that keeps every mesh closed, per speed, over a range (empty
//!   bands with their edges) and over speed × a mesh phase (best placement);
//! - [`response`]: the periodic forced response with its validity check;
//! - [`overrides`]: `--kappa`, `--mesh-phase`, `--omega` applied to a case's train;
//! - [`json`]: the one JSON form of each result (the CLI prints it, Python's `to_json()`
//!   returns it);
//! - [`speed`]: operating speeds and the work bound every solve checks first.

pub mod batch;
pub mod case;
pub mod design;
pub mod error;
pub mod floquet;
pub mod json;
pub mod map;
pub mod modes;
pub mod overrides;
pub mod preload;
pub mod response;
pub mod speed;

pub use case::{CaseForm, TrainCase};
pub use error::StudyError;
pub use overrides::Overrides;
