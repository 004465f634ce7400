//! `beatnote compare A.exr B.exr`: depth error statistics between two renders and a
//! pass/fail verdict against tolerances (the math is `beatnote_output::compare_images`).

use std::path::PathBuf;

use anyhow::Result;
use beatnote_output::{Tolerances, compare_exr_files, write_diff_png};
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
        if let Some(v) = v {
            anyhow::ensure!(v.is_finite() && v >= 0.0, "{flag} {v} must be ≥ 0");
        }
    }
    let c = compare_exr_files(&args.a, &args.b, &args.channel).map_err(anyhow::Error::msg)?;
    println!("A: {}\nB: {}", args.a.display(), args.b.display());
    println!("{}", c.report());
    if let Some(path) = &args.diff {
        write_diff_png(path, &c, args.diff_range)?;
        println!("wrote {}", path.display());
    }
    let tolerances = args.tolerances();
    let violations = c.violations(&tolerances);
    let none_given = [
        tolerances.max_rmse,
        tolerances.max_abs,
        tolerances.max_p99,
        tolerances.max_mask_mismatch,
    ]
    .iter()
    .all(Option::is_none);
    if none_given {
        // A report is not a verdict: a 1 % depth change would have "passed".
        println!(
            "no tolerance given, so nothing was checked: add --max-rmse, --max-abs, --max-p99 \
             or --max-mask-mismatch to pass or fail"
        );
        Ok(())
    } else if violations.is_empty() {
        println!("PASS");
        Ok(())
    } else {
        anyhow::bail!("FAIL: {}", violations.join("; "))
    }
}
