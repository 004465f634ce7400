//! `beatnote compare A.exr B.exr`: depth error statistics between two renders and a
//! pass/fail verdict against tolerances (the math is `beatnote_output::compare_images`).

use std::path::PathBuf;

use anyhow::Result;
use beatnote_output::{Comparison, Tolerances, compare_exr_files, write_diff_png};
use clap::Args;

/// Arguments of `beatnote compare`.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// The reference EXR (A).
    pub a: PathBuf,
    /// The EXR to check (B); differences are B − A.
    pub b: PathBuf,
    /// Channel to compare; pixels count where the `valid` channel of both is 1.
    #[arg(long, default_value = "Z")]
    pub channel: String,
    /// Fail when the RMSE of B − A (channel units, metres for depths) exceeds this.
    #[arg(long, value_name = "M")]
    pub max_rmse: Option<f64>,
    /// Fail when the largest |B − A| exceeds this.
    #[arg(long, value_name = "M")]
    pub max_abs: Option<f64>,
    /// Fail when the 99th percentile of |B − A| exceeds this.
    #[arg(long, value_name = "M")]
    pub max_p99: Option<f64>,
    /// Fail when more than this fraction of all pixels is valid in only one image.
    #[arg(long, value_name = "FRAC")]
    pub max_mask_mismatch: Option<f64>,
    /// Write the signed difference B − A as a PNG (blue negative, red positive; green:
    /// valid only in A, magenta: only in B).
    #[arg(long, value_name = "OUT.png")]
    pub diff: Option<PathBuf>,
    /// Half-range of the difference image's colours [default: the largest |B − A|].
    #[arg(long, value_name = "M")]
    pub diff_range: Option<f64>,
}

impl CompareArgs {
    pub fn tolerances(&self) -> Tolerances {
        Tolerances {
            max_rmse: self.max_rmse,
            max_abs: self.max_abs,
            max_p99: self.max_p99,
            max_mask_mismatch: self.max_mask_mismatch,
        }
    }
}

/// A tolerance or colour range must be a finite number ≥ 0; `name` is how the user
/// gave it (`--max-rmse` here, `max_rmse` in Python).
pub fn check_limit(name: &str, value: Option<f64>) -> Result<()> {
    if let Some(v) = value {
        anyhow::ensure!(v.is_finite() && v >= 0.0, "{name} {v} must be ≥ 0");
    }
    Ok(())
}

/// What a comparison concludes against the tolerances.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// No tolerance was given: a report is not a verdict (a 1 % depth change would have
    /// "passed").
    NothingChecked,
    Pass,
    /// One message per tolerance exceeded.
    Fail(Vec<String>),
}

pub fn verdict(c: &Comparison, tolerances: &Tolerances) -> Verdict {
    let none_given = [
        tolerances.max_rmse,
        tolerances.max_abs,
        tolerances.max_p99,
        tolerances.max_mask_mismatch,
    ]
    .iter()
    .all(Option::is_none);
    let violations = c.violations(tolerances);
    if none_given {
        Verdict::NothingChecked
    } else if violations.is_empty() {
        Verdict::Pass
    } else {
        Verdict::Fail(violations)
    }
}

/// Runs the comparison, prints the report; an error (non-zero exit) when a tolerance
/// is exceeded or the files cannot be compared.
pub fn run(args: &CompareArgs) -> Result<()> {
    for (flag, v) in [
        ("--max-rmse", args.max_rmse),
        ("--max-abs", args.max_abs),
        ("--max-p99", args.max_p99),
        ("--max-mask-mismatch", args.max_mask_mismatch),
        ("--diff-range", args.diff_range),
    ] {
        check_limit(flag, v)?;
    }
    let c = compare_exr_files(&args.a, &args.b, &args.channel).map_err(anyhow::Error::msg)?;
    println!("A: {}\nB: {}", args.a.display(), args.b.display());
    println!("{}", c.report());
    if let Some(path) = &args.diff {
        write_diff_png(path, &c, args.diff_range)?;
        println!("wrote {}", path.display());
    }
    match verdict(&c, &args.tolerances()) {
        Verdict::NothingChecked => {
            println!(
                "no tolerance given, so nothing was checked: add --max-rmse, --max-abs, --max-p99 \
                 or --max-mask-mismatch to pass or fail"
            );
            Ok(())
        }
        Verdict::Pass => {
            println!("PASS");
            Ok(())
        }
        Verdict::Fail(violations) => anyhow::bail!("FAIL: {}", violations.join("; ")),
    }
}
