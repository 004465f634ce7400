//! Device faults and interruption: a lost device, an allocation or submission the device
//! refused, and Ctrl-C, each ending the render with a clear message and no partial file.
//!
//! * wgpu's default for an error outside an error scope (out of memory, a failed
//!   submission) is to panic. [`FaultWatch`] replaces that handler with one that records
//!   the error, and installs a device-lost callback; after the render, [`FaultWatch::check`]
//!   turns what was recorded into the error the user sees (it takes precedence over the
//!   follow-on errors such a fault causes, such as a failed readback).
//! * Outputs are written atomically (temporary sibling, fsync, rename:
//!   `beatnote_output::write_atomic`). [`install_interrupt_handler`] turns the first
//!   SIGINT/SIGTERM into a flag that the CLI's progress callback acts on
//!   ([`check_interrupt`]) between two GPU dispatches: it unwinds out of the render, so
//!   every destructor runs (temporary files are removed), and `main` exits with status
//!   130. The files of the previous render are untouched. A second signal ends the
//!   process at once, as the signal would by default, but never between a temporary
//!   file's creation and its rename (it waits for [`writing`]). A SIGKILL or power loss
//!   *during* the final write (milliseconds) can leave one `.NAME.tmp-PID-N` file beside
//!   the output; never a partial output.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use beatnote_gpu::GpuContext;

/// Uncaptured device errors and device loss, recorded while a render runs.
#[derive(Clone, Default)]
pub struct FaultWatch {
    errors: Arc<Mutex<Vec<String>>>,
    lost: Arc<Mutex<Option<String>>>,
}

impl FaultWatch {
    /// Routes `ctx`'s uncaptured errors and device loss into a new watch (replacing any
    /// earlier watch on that device).
    pub fn install(ctx: &GpuContext) -> Self {
        let watch = Self::default();
        let errors = watch.errors.clone();
        ctx.device
            .on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
                let text = match &error {
                    wgpu::Error::OutOfMemory { .. } => format!("out of device memory: {error}"),
                    _ => error.to_string(),
                };
                lock(&errors).push(text);
            }));
        let lost = watch.lost.clone();
        ctx.device.set_device_lost_callback(move |reason, message| {
            *lock(&lost) = Some(format!("{reason:?}: {message}"));
        });
        watch
    }

    /// Whether the device still works: maps a 4-byte buffer (wgpu has no "is lost" query,
    /// a device lost before [`install`](Self::install) never calls the callback, and
    /// work on a lost device fails silently, without errors, as WebGPU specifies).
    pub fn preflight(&self, ctx: &GpuContext) -> anyhow::Result<()> {
        let probe = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("preflight"),
            size: 4,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let (tx, rx) = std::sync::mpsc::channel();
        probe.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        let polled = ctx.device.poll(wgpu::PollType::wait_indefinitely());
        let mapped = rx.try_recv();
        let problem = match (polled, mapped) {
            (Ok(_), Ok(Ok(()))) => None,
            (Err(e), _) => Some(e.to_string()),
            (_, Ok(Err(e))) => Some(e.to_string()),
            (_, Err(_)) => Some("a buffer mapping never completed".to_owned()),
        };
        match problem.or_else(|| lock(&self.lost).clone()) {
            Some(e) => anyhow::bail!(
                "the GPU device was lost before the render started ({}); nothing was written: \
                 rerun it (check the driver with `beatnote adapters`)",
                e.trim()
            ),
            None => Ok(()),
        }
    }

    /// Runs `render` and returns its result, unless the device was lost or refused work
    /// meanwhile: then an error that says so and what to try. A panic inside `render` that
    /// such a fault explains (wgpu panics on some calls to a lost device) becomes that
    /// error too; any other panic, and an interrupt's unwinding, go on.
    pub fn run<T, E: Into<anyhow::Error>>(
        &self,
        render: impl FnOnce() -> Result<T, E>,
    ) -> anyhow::Result<T> {
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(render)) {
            Ok(result) => self.check(result),
            Err(payload) => {
                if !payload.is::<Interrupted>()
                    && (lock(&self.lost).is_some() || !lock(&self.errors).is_empty())
                {
                    self.check(Ok::<(), anyhow::Error>(()))?;
                }
                std::panic::resume_unwind(payload)
            }
        }
    }

    /// `result`, unless the device was lost or refused work meanwhile (see [`run`](Self::run)).
    pub fn check<T, E: Into<anyhow::Error>>(&self, result: Result<T, E>) -> anyhow::Result<T> {
        if let Some(lost) = lock(&self.lost).clone() {
            anyhow::bail!(
                "the GPU device was lost during the render ({lost}); nothing was written. The \
                 driver reset or the device was removed: rerun it (a smaller --tile-pixels \
                 shortens each submission, which helps when a watchdog resets the GPU)"
            );
        }
        let errors = lock(&self.errors).clone();
        if let Some(first) = errors.first() {
            let oom = errors.iter().any(|e| e.starts_with("out of device memory"));
            anyhow::bail!(
                "the GPU refused part of the render ({first}{}); nothing was written{}",
                if errors.len() > 1 {
                    format!(", and {} more errors", errors.len() - 1)
                } else {
                    String::new()
                },
                if oom {
                    ": lower --tile-pixels or camera.resolution, or use a GPU with more memory"
                } else {
                    ""
                }
            );
        }
        result.map_err(Into::into)
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Set by the first SIGINT/SIGTERM.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// The payload [`check_interrupt`] unwinds with (no panic message is printed for it).
#[derive(Debug)]
pub struct Interrupted;

/// Whether an interrupt has been received.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// After an interrupt, unwinds (with [`Interrupted`], through `resume_unwind`: no panic
/// hook, no message) out of whatever called it: call it where stopping is safe, such as
/// the render's progress callback (between GPU dispatches), and catch it in `main`.
pub fn check_interrupt() {
    if interrupted() {
        std::panic::resume_unwind(Box::new(Interrupted));
    }
}

/// Held while output files are written; a second interrupt waits for it.
static WRITING: Mutex<()> = Mutex::new(());

/// Holds off the hard stop of a second interrupt until the returned guard is dropped:
/// take it around writing a render's files, so the process never ends between a
/// temporary file's creation and its rename.
pub fn writing() -> MutexGuard<'static, ()> {
    lock(&WRITING)
}

/// SIGINT/SIGTERM: the first sets the flag [`check_interrupt`] acts on; a second ends the
/// process as the signal does by default (after a write in progress; no destructors or
/// atexit handlers run, so no driver teardown races the GPU threads).
#[cfg(unix)]
pub fn install_interrupt_handler() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("beatnote-signals".into())
        .spawn(move || {
            let mut signals = signals.forever();
            if signals.next().is_some() {
                INTERRUPTED.store(true, Ordering::SeqCst);
                eprintln!(
                    "\ninterrupted: stopping after the current GPU dispatch (again to stop at \
                     once); the previous outputs stay as they are"
                );
            }
            if let Some(signal) = signals.next() {
                // Wait for a write in progress; never released, so no new one starts.
                let _guard = writing();
                let _ = signal_hook::low_level::emulate_default_handler(signal);
                std::process::exit(128 + signal);
            }
        })?;
    Ok(())
}

/// Elsewhere the default Ctrl-C behaviour stays (outputs are still written atomically).
#[cfg(not(unix))]
pub fn install_interrupt_handler() -> std::io::Result<()> {
    Ok(())
}
