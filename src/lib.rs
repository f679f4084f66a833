//! strutt — stability and vibration of parametrically excited gear drives.
//!
//! This facade re-exports the workspace crates so that the top-level `tests/` and
//! `benches/` (and downstream users) can reach every layer through one dependency.
pub use strutt_floquet as floquet;
pub use strutt_hb as hb;
pub use strutt_map as map;
pub use strutt_model as model;
pub use strutt_ode as ode;
pub use strutt_sim as sim;
