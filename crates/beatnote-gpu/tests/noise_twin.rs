//! The GPU noise stage (shaders/noise.wgsl) frame by frame against its plain-Rust twin
//! `beatnote_sensor::noise::noisy_frame`: the same f32 arithmetic and the same PCG4D
//! streams keyed by (seed, pixel, frame), for each set of effects the shader
//! specialises on, over means that reach every Poisson branch (inversion below 12, PTRS
//! below 2^24, the normal approximation above; zero and negative means clamped) and
//! saturation, through two measurements (the second at a frame offset) and three
//! tilings, which must give the same bits.
//!
//! The GPU's log, exp and sqrt are not Rust's to the bit, so an accept/reject decision
//! exactly at its boundary may go the other way: integer-valued frames (Poisson counts,
//! ADC codes) must agree except for a tiny fraction, each by a plausible amount; frames
//! with Gaussian read noise (no ADC) must agree within a few ulps of the electron count.

use beatnote_gpu::GpuContext;
use beatnote_gpu::noise::{SATURATED_FRAME, noisy_frames};
use beatnote_sensor::config::{SensorConfig, Waveform};
use beatnote_sensor::model::SensorModel;
use beatnote_sensor::noise::{NoiseModel, noisy_frame};

fn gpu() -> GpuContext {
    match GpuContext::new(std::env::var("BEATNOTE_ADAPTER").ok().as_deref()) {
        Ok(ctx) => ctx,
        Err(e) => panic!("GPU tests need a Vulkan adapter: {e}"),
    }
}

const SEED: [u32; 2] = [0x1234_5678, 0x9abc_def0];
/// Absolute index of the first pixel: the streams are keyed by it.
const FIRST_PIXEL: u32 = 1000;
const PIXELS: usize = 384;
/// Tile sizes: all at once, ragged (not a multiple of the workgroup), one workgroup.
const TILINGS: [u32; 3] = [PIXELS as u32, 100, 64];

/// Expected electrons the frames are set to, cycled over pixels and frames: negative
/// (clamped to 0 before the Poisson draw), zero, the inversion branch (< 12), PTRS
/// (12 ≤ λ < 2^24), the normal approximation (≥ 2^24), and around the full well and ADC
/// clip of the saturating cases.
const MEANS_E: [f32; 20] = [
    -7.0,
    -0.25,
    0.0,
    1e-3,
    0.37,
    2.0,
    5.5,
    11.99,
    12.0,
    30.0,
    250.0,
    1e4,
    16_370.0,
    19_990.0,
    3.3e5,
    1.6e7,
    16_777_216.0,
    1e8,
    1e9,
    4.5,
];

/// Frames of the two measurements (4 and 3 steps): the second starts at frame offset 4.
const STEPS: [&[f64]; 2] = [&[0.0, 90.0, 180.0, 270.0], &[0.0, 120.0, 240.0]];
/// Ambient + dark electrons of each frame of each measurement.
const OFFSETS_E: [&[f64]; 2] = [&[0.0, 0.5, 3.0, 0.0], &[0.0, 1.5, 0.25]];

struct Case {
    name: &'static str,
    shot: bool,
    read_noise_e: f64,
    full_well_e: Option<f64>,
    adc: Option<(u32, f64)>,
    electrons_per_unit: f64,
    /// Largest fraction of frames whose integer value (Poisson count, ADC code, or
    /// saturated or not) may differ. Measured on lavapipe, see each case: none of the
    /// 2 688 frames here, at most 5.6e-5 with 100× the pixels.
    max_mismatch: f64,
}

/// The sensor: two homodyne measurements with the case's noise on both.
fn sensor(case: &Case) -> SensorModel {
    let tables = STEPS.map(|steps| {
        let mut cfg = SensorConfig::homodyne(Waveform::Sine, 30e6);
        cfg.phase_steps_deg = steps.to_vec();
        cfg.model().unwrap().tables.remove(0)
    });
    let noise = OFFSETS_E
        .iter()
        .map(|offsets| NoiseModel {
            electrons_per_unit: case.electrons_per_unit,
            offset_e: offsets.to_vec(),
            shot: case.shot,
            read_noise_e: case.read_noise_e,
            adc: case.adc,
            full_well_e: case.full_well_e,
        })
        .collect();
    SensorModel::from_tables(tables.to_vec(), Default::default(), Some(noise))
}

/// One frame's place: its measurement, frame within it, frame index of its stream.
fn frame_places(sensor: &SensorModel) -> Vec<(usize, usize, u32)> {
    let mut places = Vec::new();
    let mut offset = 0;
    for (t, table) in sensor.tables.iter().enumerate() {
        places.extend((0..table.frames).map(|k| (t, k, offset + k as u32)));
        offset += table.frames as u32;
    }
    places
}

/// Read-noise tolerance, beyond 8 ulps of the electron count, in units of σ_read:
/// 2^-15. Measured on lavapipe: at most 7.1e-6 σ (2.1e-5 e⁻ at σ = 3 e⁻) over 268 800
/// frames, 1.5e-6 σ over the 2 688 frames here.
const READ_TOLERANCE: f32 = 1.0 / 32768.0;

/// Spacing of f32 at |x|.
fn ulp(x: f32) -> f32 {
    let a = x.abs().max(f32::MIN_POSITIVE);
    f32::from_bits(a.to_bits() + 1) - a
}

/// What one case measured.
#[derive(Default, Debug)]
struct Tally {
    frames: usize,
    saturated: usize,
    changed: usize,
    /// Frames whose integer part (Poisson count or ADC code) differs.
    mismatched: usize,
    /// Largest |GPU − CPU| of the other frames with read noise, as a fraction of
    /// their tolerance.
    worst_read: f32,
}

fn compare(case: &Case, ctx: &GpuContext) -> Tally {
    let sensor = sensor(case);
    let noise = sensor.noise.as_ref().unwrap();
    let places = frame_places(&sensor);
    let per_pixel = places.len();
    let scale = case.electrons_per_unit as f32;
    // Frame values giving MEANS_E electrons, cycled so that each mean meets every frame.
    let means: Vec<f32> = (0..PIXELS * per_pixel)
        .map(|i| MEANS_E[(i / per_pixel + 3 * (i % per_pixel)) % MEANS_E.len()])
        .collect();
    let input: Vec<f32> = means
        .iter()
        .enumerate()
        .map(|(i, &m)| {
            let (t, k, _) = places[i % per_pixel];
            (m - noise[t].offset_e[k] as f32) / scale
        })
        .collect();
    let runs: Vec<Vec<f32>> = TILINGS
        .iter()
        .map(|&tile| noisy_frames(ctx, &sensor, SEED, FIRST_PIXEL, tile, &input).unwrap())
        .collect();
    for (run, tile) in runs.iter().zip(TILINGS).skip(1) {
        let same = run
            .iter()
            .zip(&runs[0])
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(
            same,
            "{}: tiles of {tile} px give other bits than one tile",
            case.name
        );
    }
    let sigma = case.read_noise_e as f32;
    // Read noise in electrons, unquantised (no ADC): within a few ulps of the count,
    // plus what the built-in log (Vulkan: 2^-21 absolute near 1) can do to the
    // Box–Muller radius.
    let read_tolerance =
        |e: f32| (sigma > 0.0 && case.adc.is_none()).then(|| 8.0 * ulp(e) + sigma * READ_TOLERANCE);
    // Where a frame saturates, electrons: the full well, or the ADC's top code.
    let saturation_e =
        case.full_well_e
            .unwrap_or(f64::MAX)
            .min(case.adc.map_or(f64::MAX, |(bits, g)| {
                (((1u64 << bits) - 1) as f64 - 0.5) * g
            })) as f32;
    let mut tally = Tally {
        frames: input.len(),
        ..Default::default()
    };
    for (i, (&gpu, &value)) in runs[0].iter().zip(&input).enumerate() {
        let pixel = FIRST_PIXEL + (i / per_pixel) as u32;
        let (t, k, frame) = places[i % per_pixel];
        let cpu = noisy_frame(&noise[t], SEED, pixel, frame, k, value);
        let what = || {
            format!(
                "{}: pixel {pixel} frame {frame}, λ = {} e⁻: GPU {gpu}, CPU {cpu:?}",
                case.name, means[i]
            )
        };
        if gpu != value {
            tally.changed += 1;
        }
        // What a draw that went the other way can move a frame by, electrons: several
        // σ of the Poisson draw, an ulp of the count, the read noise, an ADC step.
        let lambda = means[i].max(0.0);
        let plausible = 8.0 * lambda.sqrt().max(1.0)
            + 2.0 * ulp(lambda)
            + 10.0 * sigma
            + case.adc.map_or(0.0, |(_, g)| g as f32);
        let offset = noise[t].offset_e[k] as f32;
        let electrons = |v: f32| v * scale + offset;
        let gpu_e = (gpu != SATURATED_FRAME).then(|| electrons(gpu));
        match (gpu_e, cpu.map(electrons)) {
            (None, None) => tally.saturated += 1,
            (Some(g), Some(c)) => {
                if gpu == cpu.unwrap() {
                    continue;
                }
                let de = (g - c).abs();
                if let Some(tolerance) = read_tolerance(c.abs().max(g.abs())) {
                    if de <= tolerance {
                        tally.worst_read = tally.worst_read.max(de / tolerance);
                        continue;
                    }
                    // Beyond it, only a Poisson count that differs: by whole electrons.
                    assert!(
                        case.shot && (de - de.round()).abs() <= tolerance,
                        "{} (by {de} e⁻, read noise tolerance {tolerance} e⁻)",
                        what()
                    );
                }
                assert!(de <= plausible, "{} (by {de} e⁻)", what());
                tally.mismatched += 1;
            }
            // Saturated on one side only: the other must lie at the threshold.
            (Some(e), None) | (None, Some(e)) => {
                assert!(
                    (e - saturation_e).abs() <= plausible,
                    "{} (saturates at {saturation_e} e⁻)",
                    what()
                );
                tally.mismatched += 1;
            }
        }
    }
    tally
}

fn check(case: Case) {
    let tally = compare(&case, &gpu());
    eprintln!("{}: {tally:?}", case.name);
    let fraction = tally.mismatched as f64 / tally.frames as f64;
    assert!(
        fraction <= case.max_mismatch,
        "{}: {} of {} frames differ ({fraction:.2e})",
        case.name,
        tally.mismatched,
        tally.frames
    );
    // The noise did something, and the saturating cases saturated only some frames.
    assert!(tally.changed > tally.frames / 2, "{}: {tally:?}", case.name);
    if case.full_well_e.is_some() || case.adc.is_some() {
        assert!(
            tally.saturated > 0 && tally.saturated < tally.frames / 2,
            "{}: {tally:?}",
            case.name
        );
    } else {
        assert_eq!(tally.saturated, 0, "{}", case.name);
    }
}

const PLAIN: Case = Case {
    name: "",
    shot: false,
    read_noise_e: 0.0,
    full_well_e: None,
    adc: None,
    electrons_per_unit: 2.0,
    max_mismatch: 0.0,
};

#[test]
fn shot_only() {
    check(Case {
        name: "shot",
        // Measured: 0 of 2 688; 0 of 268 800 with 100× the pixels.
        shot: true,
        max_mismatch: 1e-3,
        ..PLAIN
    });
}

#[test]
fn shot_and_read_noise() {
    check(Case {
        name: "shot + read",
        // Measured: 0 of 2 688; 0 of 268 800 (read noise within 0.23 of its tolerance).
        shot: true,
        read_noise_e: 3.0,
        max_mismatch: 1e-3,
        ..PLAIN
    });
}

#[test]
fn read_noise_only() {
    check(Case {
        name: "read",
        // Nothing integer: every frame within the read-noise tolerance (measured: at most
        // 0.14 of it here, 0.25 over 268 800 frames).
        read_noise_e: 3.0,
        // Not a power of two: the frame ↔ electron conversions round too.
        electrons_per_unit: 3.7,
        ..PLAIN
    });
}

#[test]
fn shot_read_full_well_and_adc() {
    check(Case {
        name: "shot + read + full well + ADC",
        // Measured: 0 of 2 688; 5 of 268 800 (1.9e-5): three one code apart, two one
        // code below the top code on the GPU, saturated on the CPU.
        shot: true,
        read_noise_e: 3.0,
        full_well_e: Some(20_000.0),
        adc: Some((12, 4.0)),
        max_mismatch: 1e-3,
        ..PLAIN
    });
}

#[test]
fn shot_and_full_well() {
    check(Case {
        name: "shot + full well",
        // Measured: 0 of 2 688; 0 of 268 800.
        shot: true,
        full_well_e: Some(20_000.0),
        electrons_per_unit: 3.7,
        max_mismatch: 1e-3,
        ..PLAIN
    });
}

#[test]
fn read_noise_and_adc() {
    check(Case {
        name: "read + ADC",
        // Measured: 0 of 2 688; 15 of 268 800 (5.6e-5), each one code apart: read noise
        // a few ulps either side of a rounding edge.
        read_noise_e: 3.0,
        adc: Some((14, 1.5)),
        max_mismatch: 1e-3,
        ..PLAIN
    });
}
