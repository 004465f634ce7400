//! GPU time of every compute pass, from timestamp queries where the adapter has them
//! (`wgpu::Features::TIMESTAMP_QUERY`; lavapipe does). Each pass writes a begin/end
//! pair into one query set; the set is resolved and read back only when it is full and
//! once at the end of the render, never per dispatch, so the trace stage's many short
//! dispatches pay nothing but the two timestamp writes.

use crate::passes::read_back;
use crate::stats::RenderStats;
use crate::{GpuContext, GpuError};

/// Begin/end pairs the query set holds (wgpu allows at most 4096 queries per set).
const PAIRS: u32 = wgpu::QUERY_SET_MAX_QUERIES / 2;

pub(crate) struct PassTimer {
    /// None where the adapter has no timestamps: every pass then runs untimed.
    queries: Option<Queries>,
    /// Stage name → GPU seconds of its passes read back so far.
    totals: Vec<(&'static str, f64)>,
}

struct Queries {
    set: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    /// The stage of each pair written since the last read-back, in pair order.
    pending: Vec<&'static str>,
    /// Nanoseconds per timestamp tick.
    period_ns: f64,
}

impl PassTimer {
    /// Times passes when `ctx` has timestamps; otherwise does nothing.
    pub fn new(ctx: &GpuContext) -> Self {
        let queries = ctx.timestamps.then(|| Queries {
            set: ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("pass_timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: PAIRS * 2,
            }),
            resolved: ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("pass_timestamps_resolved"),
                size: PAIRS as u64 * 2 * wgpu::QUERY_SIZE as u64,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            pending: Vec::new(),
            period_ns: ctx.queue.get_timestamp_period() as f64,
        });
        Self {
            queries,
            totals: Vec::new(),
        }
    }

    /// Times nothing (callers outside a render: the stage tests).
    pub fn off() -> Self {
        Self {
            queries: None,
            totals: Vec::new(),
        }
    }

    /// The timestamp writes for the next pass, billed to `stage`; None when untimed.
    /// Every pass timed before must have been submitted (each call site submits its
    /// pass at once): a full set is read back here first.
    pub fn writes(
        &mut self,
        ctx: &GpuContext,
        stage: &'static str,
    ) -> Result<Option<wgpu::ComputePassTimestampWrites<'_>>, GpuError> {
        if self
            .queries
            .as_ref()
            .is_some_and(|q| q.pending.len() as u32 == PAIRS)
        {
            self.read(ctx)?;
        }
        Ok(self.queries.as_mut().map(|q| {
            let pair = q.pending.len() as u32;
            q.pending.push(stage);
            wgpu::ComputePassTimestampWrites {
                query_set: &q.set,
                beginning_of_pass_write_index: Some(2 * pair),
                end_of_pass_write_index: Some(2 * pair + 1),
            }
        }))
    }

    /// Reads back every pending pair and adds its duration to its stage's total.
    fn read(&mut self, ctx: &GpuContext) -> Result<(), GpuError> {
        let Some(q) = self.queries.as_mut() else {
            return Ok(());
        };
        if q.pending.is_empty() {
            return Ok(());
        }
        let queries = 2 * q.pending.len() as u32;
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.resolve_query_set(&q.set, 0..queries, &q.resolved, 0);
        ctx.queue.submit([enc.finish()]);
        let ticks: Vec<u64> = read_back(
            ctx,
            &q.resolved,
            0,
            queries as u64 * wgpu::QUERY_SIZE as u64,
        )?;
        for (stage, pair) in q.pending.drain(..).zip(ticks.chunks_exact(2)) {
            // A clock that steps back (never seen) counts as zero, not as 584 years.
            let seconds = pair[1].saturating_sub(pair[0]) as f64 * q.period_ns * 1e-9;
            match self.totals.iter_mut().find(|(s, _)| *s == stage) {
                Some((_, t)) => *t += seconds,
                None => self.totals.push((stage, seconds)),
            }
        }
        Ok(())
    }

    /// Reads back what is pending and sets each timed stage's `gpu_seconds`.
    pub fn finish(mut self, ctx: &GpuContext, stats: &mut RenderStats) -> Result<(), GpuError> {
        self.read(ctx)?;
        for (stage, seconds) in self.totals {
            if let Some(s) = stats.stages.iter_mut().find(|s| s.name == stage) {
                s.gpu_seconds = Some(seconds);
            }
        }
        Ok(())
    }
}
