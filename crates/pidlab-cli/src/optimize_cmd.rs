//! `pidlab optimize fixed-point|performance-cost|tmd`.

use crate::args::{ExcitationArgs, finite};
use crate::output::{flag_error, print_json, sig, table_of};
use anyhow::Result;
use clap::{Args, Subcommand, ValueEnum};
use pidlab_model::design::{self, Design, DesignTarget};
use pidlab_model::rms::PsiReading;
use serde::Serialize;

#[derive(Debug, Subcommand)]
pub enum OptimizeCommand {
    /// M2, fixed-point theory (Eq. 45): δ1*, ξ2* from (μ, δ2), μ solved for the target γ_U.
    FixedPoint(OptimizeArgs),
    /// M1, performance–cost principle (Eqs. 46–47): minimise σ_Fd over (μ, ξ2, δ1) ∈ [0.01, 1]³
    /// with γ_U ≤ target and ψ ≥ ψ0.
    PerformanceCost(OptimizeArgs),
    /// Den Hartog TMD (ξ2 = μ√(3μ/(8(1+μ)³)), δ1 = μ/(1+μ)²), μ solved for the target γ_U.
    Tmd(OptimizeArgs),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum PsiArg {
    /// Mean-square values (Eq. 36 literally; reproduces Table 2).
    MeanSquare,
    /// RMS values.
    Rms,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct OptimizeArgs {
    /// Target displacement ratio γ_U = σ_U/σ_U0 (dimensionless, in (0, 1)).
    #[arg(long, value_parser = finite)]
    target_gamma_u: f64,
    /// Inherent damping ratio of the structure ξ1 (dimensionless, (0, 1]).
    #[arg(long, default_value_t = 0.02, value_parser = finite)]
    xi1: f64,
    /// Nominal stiffness ratio of the PID δ2 = k_d/k (dimensionless, [0, 1]; ignored by tmd).
    #[arg(long, default_value_t = 0.01, value_parser = finite)]
    delta2: f64,
    #[command(flatten)]
    excitation: ExcitationArgs,
    /// Lower bound ψ0 of the performance–cost index (Eq. 47; dimensionless).
    #[arg(long, default_value_t = 1.5, value_parser = finite)]
    psi0: f64,
    /// Reading of ψ: mean-square (paper) or RMS values (docs/model.md Decision 3).
    #[arg(long, value_enum, default_value = "mean-square")]
    psi_reading: PsiArg,
    /// Print one JSON object (keys mu, xi2, delta1, delta2, gamma_u, gamma_fd, psi).
    #[arg(long)]
    json: bool,
}

impl OptimizeArgs {
    fn target(&self) -> DesignTarget {
        DesignTarget {
            target_gamma_u: self.target_gamma_u,
            xi1: self.xi1,
            delta2: self.delta2,
            spectrum: self.excitation.spectrum(),
            psi0: self.psi0,
            psi_reading: match self.psi_reading {
                PsiArg::MeanSquare => PsiReading::MeanSquare,
                PsiArg::Rms => PsiReading::Rms,
            },
        }
    }
}

/// The design, and with the performance-cost method its two solves.
#[derive(Serialize)]
struct Out {
    #[serde(flatten)]
    design: Design,
    #[serde(skip_serializing_if = "Option::is_none")]
    reduced: Option<Design>,
    #[serde(skip_serializing_if = "Option::is_none")]
    general: Option<Design>,
}

fn out(design: Design) -> Out {
    Out {
        design,
        reduced: None,
        general: None,
    }
}

pub fn run(c: OptimizeCommand) -> Result<()> {
    let (a, o) = match c {
        OptimizeCommand::FixedPoint(a) => {
            let d = design::fixed_point(&a.target()).map_err(flag_error)?;
            (a, out(d))
        }
        OptimizeCommand::Tmd(a) => {
            let d = design::tmd(&a.target()).map_err(flag_error)?;
            (a, out(d))
        }
        OptimizeCommand::PerformanceCost(a) => {
            let r = design::performance_cost(&a.target()).map_err(flag_error)?;
            let mut o = out(r.design);
            o.reduced = r.reduced;
            o.general = r.general;
            (a, o)
        }
    };
    if a.json {
        return print_json(&o);
    }
    let d = &o.design;
    let values = [
        d.mu, d.xi2, d.delta1, d.delta2, d.gamma_u, d.gamma_fd, d.psi,
    ];
    let row = [
        vec![d.method.label().to_string()],
        values.map(|v| sig(v, 5)).to_vec(),
    ]
    .concat();
    let header = [
        "method", "mu", "xi2", "delta1", "delta2", "gamma_u", "gamma_fd", "psi",
    ];
    println!("{}", table_of(&header, [row]));
    if let (Some(r), Some(g)) = (o.reduced, o.general) {
        println!(
            "reduced 1-D solve: mu = {:.6}, gamma_fd = {:.6}; general COBYLA: mu = {:.6}, gamma_fd = {:.6}",
            r.mu, r.gamma_fd, g.mu, g.gamma_fd
        );
    }
    println!(
        "excitation {}, xi1 = {}, target gamma_u = {}",
        a.excitation.spectrum().label(),
        a.xi1,
        a.target_gamma_u
    );
    Ok(())
}
