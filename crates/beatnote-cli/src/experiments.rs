//! `beatnote experiments`: the paper's precision experiments (Figs. 9–11) on one pixel,
//! through the plain-Rust reference of the modulation, noise and decode stages (the
//! math the GPU stages are tested against): each decoded sample is a fresh set of
//! frames with its own shot and read noise, the elements' drift advancing in time and
//! the target vibrating. Writes one CSV per figure panel and a Markdown summary.

use std::path::Path;

use anyhow::Result;
use beatnote_sensor::config::{
    DriftConfig, NoiseConfig, PhotonConfig, SensorConfig, VibrationConfig,
};
use beatnote_sensor::decode::{PixelHistogram, decode, frames};
use beatnote_sensor::noise::{HC_J_M, noisy_frame};
use beatnote_sensor::perturb::{DriftProcess, perturbed};
use beatnote_sensor::phase::{C_M_PER_S, PATH_QUANTUM_M};

/// The target: one return at this optical path (a 1 m stand-off, as in the prototype).
const PATH_M: f64 = 2.0;

/// Chosen, not predicted: 3.0e11 e⁻ per frame (printed in experiments.md; shot noise alone would give well
/// under 1 µm), 20 e⁻ read noise, and 7e-4 rad rms of phase jitter per element and
/// frame — the floor that puts the prototype near the paper's 2.8 µm and keeps the
/// precision flat under attenuation until shot noise takes over (paper Fig. 10 left).
const ELECTRONS_PER_UNIT: f64 = 1.2e14;
const READ_NOISE_E: f64 = 20.0;
const JITTER_RAD: f64 = 7e-4;

/// The prototype: 3 GHz Mach–Zehnder cascade, 10 Hz beat, 10 frames per beat period.
pub fn prototype(beat_hz: f64, attenuation_db: f64) -> SensorConfig {
    let frame_rate = 10.0 * beat_hz;
    let mut cfg = SensorConfig::mz_cascade(&[3e9], &[beat_hz], frame_rate, 10);
    cfg.range_min_m = PATH_M / 2.0 - 0.02;
    let (qe, wavelength) = (0.8, 1550e-9);
    cfg.photon = Some(PhotonConfig {
        wavelength_m: wavelength,
        quantum_efficiency: qe,
        pixel_pitch_m: None,
        f_number: None,
        collection_factor_m2_sr: Some(ELECTRONS_PER_UNIT * HC_J_M / (qe * wavelength)),
        attenuation_db,
    });
    cfg.noise = Some(NoiseConfig {
        shot: true,
        read_noise_e: READ_NOISE_E,
        ..Default::default()
    });
    cfg.drift = Some(DriftConfig {
        phase_jitter_rad: JITTER_RAD,
        ..Default::default()
    });
    cfg
}

/// A histogram (origin quanta, 1 mm bins) holding one return of unit weight at `path_m`.
fn one_return(path_m: f64) -> (u32, Vec<[f32; 2]>) {
    let origin_quanta = ((path_m - 2e-3) / PATH_QUANTUM_M) as u32;
    let rel = path_m - origin_quanta as f64 * PATH_QUANTUM_M;
    let mut bins = vec![[0.0f32; 2]; 8];
    let b = (rel / 1e-3) as usize;
    bins[b] = [1.0, (rel - b as f64 * 1e-3f32 as f64) as f32];
    (origin_quanta, bins)
}

/// Decoded paths (m) of `samples` back-to-back measurements of one pixel.
pub fn decoded_series(cfg: &SensorConfig, samples: usize, seed: u64) -> Result<Vec<(f64, f64)>> {
    decoded_series_every(cfg, samples, seed, None)
}

/// As [`decoded_series`], one measurement every `interval_s` (None: back to back),
/// as (start time s, decoded path m).
pub fn decoded_series_every(
    cfg: &SensorConfig,
    samples: usize,
    seed: u64,
    interval_s: Option<f64>,
) -> Result<Vec<(f64, f64)>> {
    let ms = cfg.measurements().map_err(|e| anyhow::anyhow!("{e}"))?;
    let model = cfg.model_seeded(seed).map_err(|e| anyhow::anyhow!("{e}"))?;
    let m = &ms[0];
    let nominal = &model.tables[0];
    let noise = model.noise.as_ref().map(|n| n[0].clone());
    let elements = m.emit.len() + m.frames[0].demod.len();
    let mut drift = cfg
        .drift
        .as_ref()
        .map(|d| DriftProcess::new(d, elements, seed));
    let duration = m.frames.len() as f64 / m.frame_rate_hz.unwrap_or(1.0 / m.frames[0].exposure_s);
    // One return of unit weight at PATH_M.
    let (origin_quanta, bins) = one_return(PATH_M);
    let h = PixelHistogram {
        origin_quanta,
        bin_width_m: 1e-3,
        bins: &bins,
    };
    let seed_words = beatnote_sensor::random::seed_words(seed);
    let mut out = Vec::with_capacity(samples);
    for s in 0..samples {
        let t0 = s as f64 * interval_s.unwrap_or(duration).max(duration);
        // Vibration is not synchronised with the camera: a fresh phase per sample.
        let vib_phase = beatnote_sensor::random::to_unit(
            beatnote_sensor::random::pcg4d([s as u32, 0, 0x76, seed_words[0]])[0],
        ) as f64
            * std::f64::consts::TAU;
        let actual =
            perturbed(m, drift.as_mut(), cfg.vibration.as_ref(), t0, vib_phase).frame_table();
        let table = nominal.with_actual_frames(&actual);
        let mut f = frames(&table, &h);
        if let Some(n) = &noise {
            for (k, x) in f.iter_mut().enumerate() {
                let frame = (s * m.frames.len() + k) as u32;
                *x = noisy_frame(n, seed_words, 0, frame, k, *x as f32)
                    .map_or(f64::NAN, |v| v as f64);
            }
        }
        out.push((t0, decode(nominal, &f).path_m));
    }
    Ok(out)
}

/// Standard deviation of the decoded range (path / 2), metres.
pub fn range_precision_m(series: &[(f64, f64)]) -> f64 {
    let n = series.len() as f64;
    let mean = series.iter().map(|s| s.1).sum::<f64>() / n;
    (series.iter().map(|s| (s.1 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() / 2.0
}

/// A decoded series as (time, range = path / 2) rows.
fn write_range_series(dir: &Path, name: &str, series: &[(f64, f64)]) -> Result<()> {
    let rows: Vec<Vec<f64>> = series.iter().map(|s| vec![s.0, s.1 / 2.0]).collect();
    write_csv(dir, name, "time_s,decoded_range_m", &rows)
}

/// Mean noise-free electrons per frame of the single return (signal plus offsets).
pub fn dc_electrons_per_frame(cfg: &SensorConfig) -> Result<f64> {
    let model = cfg.model().map_err(|e| anyhow::anyhow!("{e}"))?;
    let noise = model.noise.as_ref().map(|n| n[0].clone());
    let Some(noise) = noise else { return Ok(0.0) };
    let (origin_quanta, bins) = one_return(PATH_M);
    let h = PixelHistogram {
        origin_quanta,
        bin_width_m: 1e-3,
        bins: &bins,
    };
    let f = frames(&model.tables[0], &h);
    Ok(f.iter()
        .zip(&noise.offset_e)
        .map(|(x, o)| x * noise.electrons_per_unit + o)
        .sum::<f64>()
        / f.len() as f64)
}

fn write_csv(dir: &Path, name: &str, header: &str, rows: &[Vec<f64>]) -> Result<()> {
    let mut text = format!("{header}\n");
    for r in rows {
        let line: Vec<String> = r.iter().map(|x| format!("{x:.9e}")).collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    beatnote_output::write_atomic(dir.join(name), |w| {
        std::io::Write::write_all(w, text.as_bytes())
    })?;
    Ok(())
}

/// Runs every experiment; `samples` decoded samples per point (the paper used 200).
pub fn run(dir: &Path, samples: usize) -> Result<String> {
    let mut md = String::new();
    md += &fig9_left(dir, samples)?;
    md += &fig9_middle(dir)?;
    md += &fig10_left(dir, samples)?;
    md += &fig10_middle(dir, samples)?;
    md += &fig10_right(dir, samples)?;
    md += &fig11(dir)?;
    let header = format!(
        "Prototype: {:.2e} e⁻ per frame (noise-free mean), {READ_NOISE_E} e⁻ read noise, {JITTER_RAD} rad jitter per element and frame.\n\n\
         | panel | configuration | result |\n|---|---|---|\n",
        dc_electrons_per_frame(&prototype(10.0, 0.0))?
    );
    let text = format!("{header}{md}");
    beatnote_output::write_atomic(dir.join("experiments.md"), |w| {
        std::io::Write::write_all(w, text.as_bytes())
    })?;
    Ok(text)
}

/// Micrometres.
fn um(x: f64) -> f64 {
    x * 1e6
}

/// Fig. 9 left: precision at 3 GHz with a 10 Hz beat. Writes its CSV, returns its row
/// of the summary (as every panel's function below).
fn fig9_left(dir: &Path, samples: usize) -> Result<String> {
    let series = decoded_series(&prototype(10.0, 0.0), samples, 1)?;
    let p = range_precision_m(&series);
    write_range_series(dir, "fig9_left_samples.csv", &series)?;
    Ok(format!(
        "| Fig. 9 left | 3 GHz, 10 Hz beat, {samples} samples | range precision {:.2} µm (paper: 2.8 µm) |\n",
        um(p)
    ))
}

/// Fig. 9 middle: a slow, non-random wander of the electronics over 10 minutes.
fn fig9_middle(dir: &Path) -> Result<String> {
    let mut cfg = prototype(10.0, 0.0);
    cfg.drift = Some(DriftConfig {
        phase_jitter_rad: JITTER_RAD,
        frequency_wander_hz: 4.3e-6,
        frequency_wander_period_s: 600.0,
        ..Default::default()
    });
    // One sample every 2 s over 10 minutes.
    let long = decoded_series_every(&cfg, 300, 2, Some(2.0))?;
    let pl = range_precision_m(&long);
    write_range_series(dir, "fig9_middle_drift.csv", &long)?;
    Ok(format!(
        "| Fig. 9 middle | 10 min with a 4.3e-6 Hz, 600 s frequency wander per element | precision {:.2} µm over the window (paper: 13.9 µm) |\n",
        um(pl)
    ))
}

/// Fig. 10 left: attenuation.
fn fig10_left(dir: &Path, samples: usize) -> Result<String> {
    let mut rows = Vec::new();
    for db in [0.0, 10.0, 20.0, 30.0, 35.0, 40.0, 45.0, 50.0] {
        rows.push(vec![
            db,
            range_precision_m(&decoded_series(&prototype(10.0, db), samples, 3)?),
        ]);
    }
    write_csv(
        dir,
        "fig10_left_attenuation.csv",
        "attenuation_db,range_precision_m",
        &rows,
    )?;
    let flat = rows
        .iter()
        .take_while(|r| r[1] < 2.0 * rows[0][1])
        .last()
        .map_or(0.0, |r| r[0]);
    Ok(format!(
        "| Fig. 10 left | attenuation 0–50 dB | flat (≤ 2× the 0 dB value) up to {flat} dB, {:.1} µm at 50 dB (paper: flat to ~30–45 dB) |\n",
        um(rows.last().unwrap()[1])
    ))
}

/// Fig. 10 middle: ISO 2372 vibration zones at 37 Hz (not a multiple of the frame rate).
fn fig10_middle(dir: &Path, samples: usize) -> Result<String> {
    let mut rows = Vec::new();
    for (i, zone) in ["A", "B", "C"].iter().enumerate() {
        let mut cfg = prototype(10.0, 0.0);
        cfg.vibration = Some(VibrationConfig {
            frequency_hz: 37.0,
            amplitude_m: None,
            velocity_rms_m_s: None,
            iso2372_zone: Some(zone.to_string()),
        });
        let v = beatnote_sensor::perturb::iso2372_velocity_rms_m_s(zone).unwrap();
        rows.push(vec![
            i as f64,
            v,
            range_precision_m(&decoded_series(&cfg, samples, 4)?),
        ]);
    }
    write_csv(
        dir,
        "fig10_middle_vibration.csv",
        "iso2372_zone_index,velocity_rms_m_s,range_precision_m",
        &rows,
    )?;
    Ok(format!(
        "| Fig. 10 middle | ISO 2372 zones A, B, C at 37 Hz | {:.2}, {:.2}, {:.2} µm (paper: unaffected) |\n",
        um(rows[0][2]),
        um(rows[1][2]),
        um(rows[2][2])
    ))
}

/// Fig. 10 right: beat frequency.
fn fig10_right(dir: &Path, samples: usize) -> Result<String> {
    let mut rows = Vec::new();
    for beat in [1.0, 10.0, 100.0, 1000.0, 10000.0] {
        let mut cfg = prototype(beat, 0.0);
        cfg.detector_bandwidth_hz = Some(2.0 * beat.max(500.0));
        rows.push(vec![
            beat,
            range_precision_m(&decoded_series(&cfg, samples, 5)?),
        ]);
    }
    write_csv(
        dir,
        "fig10_right_beat.csv",
        "beat_hz,range_precision_m",
        &rows,
    )?;
    Ok(format!(
        "| Fig. 10 right | beat 1 Hz – 10 kHz (F = 10 × beat) | {:.2} µm at 1 Hz … {:.2} µm at 10 kHz (paper: 1 Hz works) |\n",
        um(rows[0][1]),
        um(rows.last().unwrap()[1])
    ))
}

/// Fig. 11: phase of a 3.25 mm delay.
fn fig11(dir: &Path) -> Result<String> {
    let mut rows = Vec::new();
    for f in [30e6, 3e9, 5e9, 7e9] {
        let mut cfg = if f < 1e9 {
            SensorConfig::homodyne(beatnote_sensor::Waveform::Sine, f)
        } else {
            SensorConfig::mz_cascade(&[f], &[10.0], 100.0, 10)
        };
        cfg.range_min_m = 0.0;
        let a = decoded_series(&cfg, 1, 6)?[0].1;
        // The same path plus 3.25 mm, decoded through a fresh pixel.
        let shifted = decode_delay(&cfg, 3.25e-3)?;
        let lambda = C_M_PER_S / f;
        let deg = ((shifted - a) / lambda).rem_euclid(1.0) * 360.0;
        rows.push(vec![f, deg, 360.0 * f * 3.25e-3 / C_M_PER_S]);
    }
    write_csv(
        dir,
        "fig11_phase_of_delay.csv",
        "frequency_hz,decoded_phase_deg,expected_deg",
        &rows,
    )?;
    Ok(format!(
        "| Fig. 11 | 3.25 mm delay at 30 MHz, 3, 5, 7 GHz | {:.3}°, {:.2}°, {:.2}°, {:.2}° (paper: 27.3° at 7 GHz) |\n",
        rows[0][1], rows[1][1], rows[2][1], rows[3][1]
    ))
}

/// Decoded path of a single noise-free return at PATH_M + delay.
fn decode_delay(cfg: &SensorConfig, delay_m: f64) -> Result<f64> {
    let model = cfg.model().map_err(|e| anyhow::anyhow!("{e}"))?;
    let l = PATH_M + delay_m;
    let (origin_quanta, bins) = one_return(l);
    let h = PixelHistogram {
        origin_quanta,
        bin_width_m: 1e-3,
        bins: &bins,
    };
    Ok(decode(&model.tables[0], &frames(&model.tables[0], &h)).path_m)
}
