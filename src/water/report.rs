//! What the last frame of a [`ShallowWater`](super::ShallowWater) did: its [`WaterReport`].

use crate::world::Measure;

/// Wall-clock time of each stage of the last frame (s), in the order they run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StageTimes {
    /// Finding the colliders that reach the water, their footprints and regions
    /// (`ms_bodies`).
    pub bodies: f64,
    /// The surface-level solves under the bodies (`ms_levels`).
    pub levels: f64,
    /// Buoyancy and drag (`ms_forces`).
    pub forces: f64,
    /// The wave steps' kernel, summed over the wave steps (`ms_wave_kernel`).
    pub wave_kernel: f64,
    /// The virtual-height solves and updates, summed over the wave steps (`ms_coupling`).
    pub coupling: f64,
    /// The summary of the heights at the end of the frame (`ms_summary`).
    pub summary: f64,
}

/// What the last frame of a [`ShallowWater`](super::ShallowWater) did: the water's volume and
/// extremes, the coupling's geometry and conjugate-gradient solves, the forces on bodies and
/// the stage times. [`Effect::diagnostics`](crate::world::Effect::diagnostics) reports the same
/// values as measures (named in each field's doc).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WaterReport {
    /// Sum of the heights (m), in `f64`: what the wave step and the disturbances conserve.
    pub height_sum: f64,
    /// Water volume, `spacing^2 sum h` (m³; `volume`).
    pub volume: f64,
    /// Change of the volume since the water was built, relative to it (`relative_volume_change`).
    pub relative_volume_change: f64,
    /// Largest deviation of a height from the rest depth, up or down (m; `max_deviation`).
    pub max_deviation: f64,
    /// Highest column (m above the floor; `max_height`).
    pub max_height: f64,
    /// Colliders whose footprint reaches the water (`colliders_touching`).
    pub colliders_touching: usize,
    /// Vertical lines cast through colliders, sub-rays included (`lines_cast`).
    pub lines_cast: usize,
    /// Columns on the masks of the virtual-height solves (`masked_columns`).
    pub masked_columns: usize,
    /// Virtual-height solves, over all wave steps and regions (`cg_solves`).
    pub cg_solves: usize,
    /// Their iterations in total (`cg_iterations`).
    pub cg_iterations: u32,
    /// The most iterations of one of them (`cg_max_iterations`).
    pub cg_max_iterations: u32,
    /// Their largest relative residual (`cg_residual`).
    pub cg_residual: f64,
    /// How many stopped at the iteration cap (`cg_capped`).
    pub cg_capped: usize,
    /// Iterations of the surface-level solves in total (`level_iterations`).
    pub level_iterations: u32,
    /// Their largest relative residual (`level_residual`).
    pub level_residual: f64,
    /// Submerged columns pushing on dynamic bodies (`submerged_columns`; the diagnostics'
    /// contact count).
    pub submerged_columns: usize,
    /// Total buoyant force on bodies (N, upwards; `buoyancy`).
    pub buoyancy: f64,
    /// Wave steps run (`wave_steps`; see
    /// [`ShallowWaterParameters::coefficients`](super::ShallowWaterParameters::coefficients)).
    pub wave_steps: u32,
    /// Courant number `c dt_w / dx` of those wave steps (`courant`; `sqrt(rate)` for
    /// [`WaveCoefficients`](super::WaveCoefficients) given per step).
    pub courant: f64,
    /// Stage times (`ms_bodies` to `ms_summary`, in ms there).
    pub times: StageTimes,
}

impl WaterReport {
    /// The report a new frame starts from: the summary of the heights kept (the geometry reads
    /// the highest column), every count of the frame at zero.
    pub(super) fn next_frame(&self) -> Self {
        WaterReport {
            height_sum: self.height_sum,
            volume: self.volume,
            relative_volume_change: self.relative_volume_change,
            max_deviation: self.max_deviation,
            max_height: self.max_height,
            ..WaterReport::default()
        }
    }

    /// The report as named measures, for the diagnostics.
    pub(super) fn measures(&self) -> Vec<Measure> {
        let t = &self.times;
        vec![
            Measure::new("volume", self.volume, "m^3"),
            Measure::new("relative_volume_change", self.relative_volume_change, ""),
            Measure::new("max_deviation", self.max_deviation, "m"),
            Measure::new("max_height", self.max_height, "m"),
            Measure::new("colliders_touching", self.colliders_touching as f64, ""),
            Measure::new("lines_cast", self.lines_cast as f64, ""),
            Measure::new("masked_columns", self.masked_columns as f64, ""),
            Measure::new("cg_solves", self.cg_solves as f64, ""),
            Measure::new("cg_iterations", self.cg_iterations as f64, ""),
            Measure::new("cg_max_iterations", self.cg_max_iterations as f64, ""),
            Measure::new("cg_residual", self.cg_residual, ""),
            Measure::new("cg_capped", self.cg_capped as f64, ""),
            Measure::new("level_iterations", self.level_iterations as f64, ""),
            Measure::new("level_residual", self.level_residual, ""),
            Measure::new("submerged_columns", self.submerged_columns as f64, ""),
            Measure::new("buoyancy", self.buoyancy, "N"),
            Measure::new("wave_steps", self.wave_steps as f64, ""),
            Measure::new("courant", self.courant, ""),
            Measure::new("ms_bodies", 1e3 * t.bodies, "ms"),
            Measure::new("ms_levels", 1e3 * t.levels, "ms"),
            Measure::new("ms_forces", 1e3 * t.forces, "ms"),
            Measure::new("ms_wave_kernel", 1e3 * t.wave_kernel, "ms"),
            Measure::new("ms_coupling", 1e3 * t.coupling, "ms"),
            Measure::new("ms_summary", 1e3 * t.summary, "ms"),
        ]
    }
}
