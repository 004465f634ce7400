//! Beat-comb lines (`unwrap = "beat_comb"`): a line's signs, frequency, beat and
//! power, the check that its beat is resolved, and the lines a `[sensor]` decodes.

use super::SensorConfig;
use crate::decode::Unwrap;
use crate::element::LINE_MERGE_HZ;
use crate::error::{SensorConfigError, err};
use crate::frames::Measurement;

/// The default comb keeps lines with at least this fraction of the all-plus line's
/// amplitude |Π G D| (weaker lines are noisy coarse steps: SPEC §12).
pub const COMB_AMPLITUDE_FLOOR: f64 = 0.01;

/// One line of a beat comb: signs s_k per element, the emitted frequency Σ s_k f_k
/// (positive: a line and its mirror are one line), its beat Σ s_k (f_emit − f_demod)
/// and its pair's magnitude Π |G_{s_k} D_{s_k}|.
#[derive(Debug, Clone, PartialEq)]
pub struct CombLine {
    pub signs: Vec<i8>,
    pub label: String,
    pub emit_hz: f64,
    pub beat_hz: f64,
    pub magnitude: f64,
}

impl CombLine {
    /// Path wavelength c / f, metres.
    pub fn wavelength_m(&self) -> f64 {
        crate::phase::C_M_PER_S / self.emit_hz
    }

    /// The beat is resolved: |β| in (0, F/2), at least F/N from every other pair
    /// reaching the detector (all harmonics, combos and signs) whose magnitude is above
    /// 1e-3 of this line's (SPEC §12).
    pub fn check(&self, m: &Measurement, table: &crate::frames::FrameTable) -> Result<(), String> {
        let beat = self.beat_hz.abs();
        let rate = m.frame_rate_hz.unwrap_or(0.0);
        if beat == 0.0 {
            return Err(format!(
                "line \"{}\" beats at 0 Hz: offset its demod elements so that their signed sum is not 0",
                self.label
            ));
        }
        if beat >= rate / 2.0 {
            return Err(format!(
                "line \"{}\" beats at {beat} Hz, at or above half the frame rate ({} Hz): raise frame_rate_hz above {} Hz or lower the demod offsets",
                self.label,
                rate / 2.0,
                2.0 * beat
            ));
        }
        if beat > m.detector_bandwidth_hz {
            return Err(format!(
                "line \"{}\" beats at {beat} Hz, outside the detector band of {} Hz",
                self.label, m.detector_bandwidth_hz
            ));
        }
        let resolution = rate / m.frames.len() as f64;
        for p in &table.pairs {
            let same_line = (p.emit_hz.abs() - self.emit_hz).abs() <= LINE_MERGE_HZ;
            if !same_line
                && (p.beat_hz.abs() - beat).abs() < resolution * (1.0 - 1e-9)
                && p.magnitude > 1e-3 * self.magnitude
            {
                return Err(format!(
                    "line \"{}\" ({} Hz, beat {beat} Hz) collides with the line emitted at {} Hz beating at {} Hz: their beats are closer than the frame resolution frame_rate_hz / frames = {resolution} Hz; choose other demod offsets or more frames (beatnote spectrum shows the comb)",
                    self.label,
                    self.emit_hz,
                    p.emit_hz.abs(),
                    p.beat_hz.abs()
                ));
            }
        }
        Ok(())
    }
}

/// "+-" → [1, −1] for `k` elements.
fn parse_signs(text: &str, k: usize) -> Result<Vec<i8>, String> {
    let signs: Vec<i8> = text
        .chars()
        .map(|c| match c {
            '+' => Ok(1),
            '-' | '−' => Ok(-1),
            '0' => Ok(0),
            other => Err(format!(
                "`{other}` in \"{text}\": use one of +, -, 0 per emit element"
            )),
        })
        .collect::<Result<_, _>>()?;
    if signs.len() != k {
        return Err(format!(
            "\"{text}\" has {} sign(s); this cascade has {k} emit elements, one sign each (e.g. \"{}\")",
            signs.len(),
            "+".repeat(k)
        ));
    }
    if signs.iter().all(|&s| s == 0) {
        return Err(format!("\"{text}\" selects no element"));
    }
    Ok(signs)
}

/// The comb line of `signs` on measurement `m` (canonical: positive emitted
/// frequency), with its pair's magnitude in `table` (`m.frame_table()`).
pub fn comb_line(m: &Measurement, table: &crate::frames::FrameTable, signs: &[i8]) -> CombLine {
    let demod = &m.frames[0].demod;
    let sum = |f: &dyn Fn(usize) -> f64| -> f64 {
        signs
            .iter()
            .enumerate()
            .map(|(k, &s)| s as f64 * f(k))
            .sum()
    };
    let mut emit_hz = sum(&|k| m.emit[k].frequency_hz);
    let mut beat_hz = sum(&|k| m.emit[k].frequency_hz - demod[k].frequency_hz);
    let mut signs = signs.to_vec();
    if emit_hz < 0.0 {
        emit_hz = -emit_hz;
        beat_hz = -beat_hz;
        signs.iter_mut().for_each(|s| *s = -*s);
    }
    let label: String = signs
        .iter()
        .map(|&s| match s {
            1 => '+',
            -1 => '-',
            _ => '0',
        })
        .collect();
    let magnitude = table
        .pairs_of(emit_hz, beat_hz)
        .fold(0.0f64, |x, p| x.max(p.magnitude));
    CombLine {
        signs,
        label,
        emit_hz,
        beat_hz,
        magnitude,
    }
}

impl SensorConfig {
    /// `unwrap = "beat_comb"`: the comb lines decoded from the one capture, longest
    /// wavelength first (SPEC §12); empty for every other unwrapping mode.
    pub fn comb_lines_of(&self, ms: &[Measurement]) -> Result<Vec<CombLine>, SensorConfigError> {
        if self.unwrap != Unwrap::BeatComb {
            if self.comb_lines.is_some() {
                return Err(err("comb_lines", "only with unwrap = \"beat_comb\""));
            }
            return Ok(Vec::new());
        }
        let m = &ms[0];
        let k = m.emit.len();
        let table = m.frame_table();
        let all_plus = comb_line(m, &table, &vec![1; k]);
        let mut lines = match &self.comb_lines {
            Some(given) => {
                if given.len() < 2 {
                    return Err(err(
                        "comb_lines",
                        "a beat comb decodes at least two lines, e.g. [\"+-\", \"++\"]",
                    ));
                }
                let mut out: Vec<CombLine> = Vec::new();
                for (i, text) in given.iter().enumerate() {
                    let field = format!("comb_lines[{i}]");
                    let signs = parse_signs(text, k).map_err(|e| err(&field, e))?;
                    let line = comb_line(m, &table, &signs);
                    if line.emit_hz == 0.0 {
                        return Err(err(
                            &field,
                            format!("\"{text}\" emits at 0 Hz: it carries no phase"),
                        ));
                    }
                    if let Some(other) = out
                        .iter()
                        .find(|o| (o.emit_hz - line.emit_hz).abs() <= LINE_MERGE_HZ)
                    {
                        return Err(err(
                            &field,
                            format!(
                                "\"{text}\" is the line \"{}\" again ({} Hz)",
                                other.label, line.emit_hz
                            ),
                        ));
                    }
                    line.check(m, &table).map_err(|e| err(&field, e))?;
                    if line.magnitude == 0.0 {
                        return Err(err(&field, format!("\"{text}\" has no power")));
                    }
                    out.push(line);
                }
                out
            }
            None => {
                let mut out: Vec<CombLine> = Vec::new();
                for code in 1..3usize.pow(k as u32) {
                    let signs: Vec<i8> = (0..k)
                        .map(|e| ((code / 3usize.pow(e as u32)) % 3) as i8 - 1)
                        .collect();
                    let line = comb_line(m, &table, &signs);
                    // Each line once (s and −s are one line), none at 0 Hz.
                    if line.emit_hz <= 0.0
                        || out
                            .iter()
                            .any(|o| (o.emit_hz - line.emit_hz).abs() <= LINE_MERGE_HZ)
                        || line.magnitude < COMB_AMPLITUDE_FLOOR * all_plus.magnitude
                        || line.check(m, &table).is_err()
                    {
                        continue;
                    }
                    out.push(line);
                }
                if out.len() < 2 {
                    return Err(err(
                        "comb_lines",
                        format!(
                            "only {} line(s) of this cascade have a resolved beat and at least {} of the all-plus line's amplitude: choose demod offsets whose signed sums differ by at least frame_rate_hz / frames, or list comb_lines",
                            out.len(),
                            COMB_AMPLITUDE_FLOOR
                        ),
                    ));
                }
                out
            }
        };
        lines.sort_by(|a, b| a.emit_hz.total_cmp(&b.emit_hz));
        Ok(lines)
    }
}
