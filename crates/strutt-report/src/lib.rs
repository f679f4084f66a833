//! strutt-report — design reports and the figures shared by the CLI and the report.
//!
//! Figures are built from result structs only (never by re-running solvers), so a figure
//! in a report and the same figure from a subcommand are identical.

pub mod figures;
