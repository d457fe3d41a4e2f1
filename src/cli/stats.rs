//! `gearsweep stats DIR --metric M [--exceed X] [--by KEY] [--json]` and
//! `gearsweep sensitivity DIR --metric M [--by KEY] [--json]`: thin fronts of
//! [`gearsweep::analysis`].

use gearsweep::analysis::{self, estimators::QUANTILES};
use std::path::PathBuf;

/// Arguments of `gearsweep stats`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A finished sweep's output directory (results.csv or results.parquet, run.json).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// The numeric metric column, e.g. dynamic_factor.
    #[arg(long, value_name = "M")]
    pub metric: String,
    /// Also the probability P(M > X) with its 95 % Wilson interval.
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    pub exceed: Option<f64>,
    /// Per value of this grid axis (e.g. speed_ratio); draws DIR/stats_M.png/.svg over it.
    #[arg(long, value_name = "KEY")]
    pub by: Option<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `gearsweep sensitivity`.
#[derive(Debug, clap::Args)]
pub struct SensArgs {
    /// A finished `method = "saltelli"` sweep's output directory.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// The numeric metric column, e.g. dynamic_factor.
    #[arg(long, value_name = "M")]
    pub metric: String,
    /// Indices per value of this grid axis (e.g. speed_ratio).
    #[arg(long, value_name = "KEY")]
    pub by: Option<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn g(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.5}")
    } else {
        "-".into()
    }
}

fn summary_line(s: &analysis::Summary) -> String {
    let mut t = format!(
        "{:>7} {:>5} {:>11} {:>11}",
        s.n,
        s.diverged,
        g(s.mean),
        g(s.sd)
    );
    for q in s.quantiles {
        t += &format!(" {:>11}", g(q));
    }
    if let Some((p, ci)) = s.exceed {
        t += &format!(" {:>9} [{}, {}]", g(p), g(ci[0]), g(ci[1]));
    }
    t
}

/// Runs `gearsweep stats`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let r = analysis::stats(
        &args.dir,
        &args.metric,
        args.exceed,
        args.by.as_deref(),
        true,
    )?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r.json())?);
        return Ok(());
    }
    let mut head = format!("{:>7} {:>5} {:>11} {:>11}", "n", "div", "mean", "sd");
    for (_, q) in QUANTILES {
        head += &format!(" {q:>11}");
    }
    if let Some(x) = r.threshold {
        let p = format!("P(>{x})");
        head += &format!(" {p:>9} (95 % Wilson)");
    }
    println!("{} in {}", r.metric, args.dir.display());
    match &r.by {
        None => {
            println!("{head}");
            println!("{}", summary_line(&r.all));
        }
        Some((key, rows)) => {
            println!("{key:>12} {head}");
            for (x, s) in rows {
                println!("{:>12} {}", x, summary_line(s));
            }
            println!("{:>12} {}", "all", summary_line(&r.all));
        }
    }
    if r.all.diverged > 0 {
        println!(
            "{} diverged point(s) are counted apart (div): not in n, the moments, quantiles or P",
            r.all.diverged
        );
    }
    for f in &r.figures {
        println!("wrote {}", f.display());
    }
    Ok(())
}

/// Runs `gearsweep sensitivity`.
pub fn run_sensitivity(args: SensArgs) -> anyhow::Result<()> {
    let r = analysis::sensitivity(&args.dir, &args.metric, args.by.as_deref(), true)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r.json())?);
        return Ok(());
    }
    println!(
        "Sobol indices of {} in {} (N = {} base samples; 95 % bootstrap intervals)",
        r.metric,
        args.dir.display(),
        r.n_base
    );
    let table = |used: usize, idx: &[gearsweep::analysis::estimators::Index]| {
        println!(
            "  {:<28} {:>9} {:>21} {:>9} {:>21}",
            "key", "S_i", "interval", "S_Ti", "interval"
        );
        for (k, i) in r.keys.iter().zip(idx) {
            println!(
                "  {:<28} {:>9} [{:>8}, {:>8}] {:>9} [{:>8}, {:>8}]",
                k,
                g(i.first),
                g(i.first_ci[0]),
                g(i.first_ci[1]),
                g(i.total),
                g(i.total_ci[0]),
                g(i.total_ci[1])
            );
        }
        if used < r.n_base {
            println!(
                "  ({} of {} base samples used: the others have a diverged evaluation)",
                used, r.n_base
            );
        }
    };
    if let Some((used, idx)) = &r.all {
        table(*used, idx);
    }
    if let Some((key, rows)) = &r.by {
        for (x, used, idx) in rows {
            println!("{key} = {x}");
            table(*used, idx);
        }
    }
    for f in &r.figures {
        println!("wrote {}", f.display());
    }
    Ok(())
}
