//! `pidlab table2`: the paper's Table 2 recomputed.

use crate::args::finite;
use crate::output::{flag_error, print_json, sig, table};
use anyhow::Result;
use clap::Args;
use pidlab_model::table2::{self, Options};
use serde::Serialize;

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct Table2Args {
    /// Kanai–Tajimi ground damping ξ_g for the seismic rows (dimensionless; 0.45 fits the
    /// paper best, 0.6 is the textbook value).
    #[arg(long, value_name = "XI_G", default_value_t = pidlab_model::Spectrum::DEFAULT_GROUND_DAMPING, value_parser = finite)]
    ground_damping: f64,
    /// Flywheel amplification μ1 = m_in/m0 giving μ0 = μ/μ1 (dimensionless; default from
    /// r0 = 16 mm, r = 109 mm, P = 10 mm).
    #[arg(long, value_parser = finite)]
    mu1: Option<f64>,
    /// Print one JSON object ({"rows": [...]}) instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Table2Args) -> Result<()> {
    let mut opts = Options {
        ground_damping: a.ground_damping,
        ..Options::default()
    };
    if let Some(m) = a.mu1 {
        if !(m.is_finite() && m > 0.0) {
            anyhow::bail!("--mu1 = {m} is out of range: allowed a finite number > 0");
        }
        opts.mu1 = m;
    }
    let t0 = std::time::Instant::now();
    let rows = table2::recompute(&opts).map_err(flag_error)?;
    let secs = t0.elapsed().as_secs_f64();
    if a.json {
        #[derive(Serialize)]
        struct Out<'a> {
            rows: &'a [table2::Row],
            #[serde(flatten)]
            options: Options,
        }
        return print_json(&Out {
            rows: &rows,
            options: opts,
        });
    }
    let mut t = table(&[
        "method",
        "condition",
        "mu",
        "(paper)",
        "mu0",
        "(paper)",
        "xi2",
        "(paper)",
        "delta1",
        "(paper)",
        "gamma_u",
        "gamma_fd",
        "(paper)",
        "psi",
    ]);
    for r in &rows {
        t.add_row(vec![
            r.method.label().to_string(),
            r.condition.to_string(),
            format!("{:.4}", r.mu),
            format!("{}", r.paper.mu),
            sig(r.mu0, 3),
            format!("{}", r.paper.mu0),
            format!("{:.4}", r.xi2),
            format!("{}", r.paper.xi2),
            format!("{:.4}", r.delta1),
            format!("{}", r.paper.delta1),
            format!("{:.4}", r.gamma_u),
            format!("{:.3}", r.gamma_fd),
            format!("{}", r.paper.gamma_fd),
            format!("{:.3}", r.psi),
        ]);
    }
    println!("{t}");
    println!(
        "Table 2 of Xie et al. (2023) recomputed in {:.3} s: xi1 = {}, delta2 = {}, Kanai-Tajimi xi_g = {} \
         (most severe, w_g = w), mu1 = {:.0}, psi in mean-square reading, F_d0 = c u0'.",
        secs, opts.xi1, opts.delta2, opts.ground_damping, opts.mu1
    );
    for r in rows.iter().filter(|r| !r.note.is_empty()) {
        println!("note {} {}: {}", r.method.label(), r.condition, r.note);
    }
    Ok(())
}
