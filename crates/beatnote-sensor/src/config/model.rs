//! `[sensor]` → [`SensorModel`](crate::model::SensorModel): the frame tables of
//! every measurement with its noise and, for a beat comb, one decode step per line.

use super::SensorConfig;
use crate::error::SensorConfigError;

impl SensorConfig {
    /// The frame tables of every measurement, the unwrapping mode and the noise.
    pub fn model(&self) -> Result<crate::model::SensorModel, SensorConfigError> {
        self.model_seeded(0)
    }

    /// As [`model`](Self::model), with drift and vibration realised from `seed`: the
    /// tables' frame coefficients are those actually recorded, their decode weights
    /// the nominal ones.
    pub fn model_seeded(&self, seed: u64) -> Result<crate::model::SensorModel, SensorConfigError> {
        let measurements = self.measurements()?;
        let noise = self.noise_models(&measurements)?;
        let comb = self.comb_lines_of(&measurements)?;
        let actual_tables: Vec<Option<crate::frames::FrameTable>> =
            match self.perturbed_measurements(&measurements, seed) {
                Some(recorded) => recorded.iter().map(|m| Some(m.frame_table())).collect(),
                None => vec![None; measurements.len()],
            };
        let tables = measurements
            .iter()
            .zip(&actual_tables)
            .map(|(m, actual)| {
                let nominal = m.frame_table();
                match actual {
                    Some(actual) => nominal.with_actual_frames(actual),
                    None => nominal,
                }
            })
            .collect();
        let mut model = crate::model::SensorModel::from_tables(tables, self.unwrap, noise);
        if !comb.is_empty() {
            // One capture; each line decodes its (actual) frames with its nominal filter.
            model.steps = comb
                .iter()
                .map(|line| {
                    let nominal = measurements[0].frame_table_for(line.emit_hz, line.beat_hz);
                    crate::model::DecodeStep {
                        capture: 0,
                        table: match &actual_tables[0] {
                            Some(actual) => nominal.with_actual_frames(actual),
                            None => nominal,
                        },
                        label: line.label.clone(),
                    }
                })
                .collect();
        }
        Ok(model)
    }
}
