//! Library use without the CLI: load the article baseline, convert it, simulate it.
//!
//! `cargo run --release --example baseline`
use strutt::model::Case;
use strutt::sim::{SimOptions, simulate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let case = Case::load(std::path::Path::new("reports/cases/baseline.toml"))?;
    if let Some(c) = &case.conversion {
        println!(
            "m_e = {:.3} kg, ω_n = {:.1} rad/s, Ω = {} ↔ pinion {:.1} rpm",
            c.equivalent_mass,
            c.omega_n,
            case.params.omega,
            c.rpm_from_omega(case.params.omega)
        );
    }
    let sim = simulate(&case.params, &SimOptions::default())?;
    let m = &sim.metrics;
    println!(
        "settling time {:?} ({}), steady peak-to-peak {:.3}",
        m.settling_time, m.settle_definition, m.steady.peak_to_peak
    );
    Ok(())
}
