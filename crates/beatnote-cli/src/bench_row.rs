//! One run of `beatnote bench`'s sweep ([`BenchRow`]) and the Pareto front over runs
//! ([`mark_pareto`]): what `bench` measures and `bench_plot` draws, kept apart from both
//! so that imports run one way (`bench` → `bench_plot` → `bench_row`, `bench` →
//! `bench_row`; `bench` re-exports both names).

/// One run of the sweep.
#[derive(Debug, Clone)]
pub struct BenchRow {
    pub setting: String,
    pub value: String,
    pub seconds: f64,
    /// Stage name → seconds.
    pub stages: Vec<(String, f64)>,
    /// Stage name → GPU seconds (timestamp queries), for the stages timed on the device.
    pub gpu_stages: Vec<(String, f64)>,
    pub rmse_m: f64,
    pub p95_m: f64,
    /// Valid pixels among those whose centre ray hits the scene.
    pub valid_fraction: f64,
    pub pareto: bool,
    /// Seconds of driver compilation the setting's first render in the process paid (its
    /// "compile" stage): the cold cost, apart from the warm figures the row reports.
    pub first_compile_s: f64,
    /// What the tracer handed the modulation: "histograms" or "phasors".
    pub tracer_output: &'static str,
    /// Seconds the cost model of `--tracer-output auto` estimates that output adds to
    /// the render ([`beatnote_gpu::render::OutputCosts`]).
    pub model_output_s: f64,
}

impl BenchRow {
    /// Seconds of stage `name` (0 when it did not run).
    pub fn stage_seconds(&self, name: &str) -> f64 {
        // One entry a stage: RenderStats merges a stage's passes under its name.
        self.stages
            .iter()
            .find(|(s, _)| s == name)
            .map_or(0.0, |(_, t)| *t)
    }

    /// GPU seconds of the stages `names` (timestamp queries); None when none of them was
    /// timed on the device.
    pub fn gpu_seconds(&self, names: &[&str]) -> Option<f64> {
        let t: Vec<f64> = (self.gpu_stages.iter())
            .filter(|(s, _)| names.contains(&s.as_str()))
            .map(|(_, t)| *t)
            .collect();
        (!t.is_empty()).then(|| t.iter().sum())
    }

    /// What the setting costs: the GPU seconds of the stages when the adapter times them
    /// (the rest of a render — setup, submission, readback — hardly depends on the
    /// setting and, on a CPU adapter, would drown the differences), else wall seconds.
    /// The Pareto front and the plot use it.
    pub fn cost_seconds(&self) -> f64 {
        if self.gpu_stages.is_empty() {
            self.seconds
        } else {
            self.gpu_stages.iter().map(|(_, t)| t).sum()
        }
    }
}

/// Marks the runs no other run beats in both cost (see [`BenchRow::cost_seconds`]) and RMSE.
pub fn mark_pareto(rows: &mut [BenchRow]) {
    let snapshot: Vec<(f64, f64)> = rows.iter().map(|r| (r.cost_seconds(), r.rmse_m)).collect();
    for (i, r) in rows.iter_mut().enumerate() {
        r.pareto = r.rmse_m.is_finite()
            && !snapshot.iter().enumerate().any(|(j, &(t, e))| {
                j != i
                    && t <= snapshot[i].0
                    && e <= snapshot[i].1
                    && (t < snapshot[i].0 || e < snapshot[i].1)
            });
    }
}
