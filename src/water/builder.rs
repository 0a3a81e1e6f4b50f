//! [`ShallowWaterBuilder`]: the pool's size, placement, depth and knobs, validated into a
//! [`ShallowWater`] of still water.

use super::grid::HeightGrid;
use super::params::ShallowWaterParameters;
use super::report::WaterReport;
use super::state::{Scratch, WaterState};
use super::ShallowWater;
use crate::error::{check_param, Result};
use crate::math::{Real, Vector};
use crate::world::Lifecycle;

/// Builds a [`ShallowWater`].
#[derive(Clone, Debug)]
pub struct ShallowWaterBuilder {
    nx: usize,
    nz: usize,
    spacing: Real,
    origin: Vector,
    rest_depth: Real,
    params: ShallowWaterParameters,
}

impl ShallowWaterBuilder {
    /// World position of column `(0, 0)` on the pool floor. Default: the origin.
    pub fn origin(mut self, origin: Vector) -> Self {
        self.origin = origin;
        self
    }

    /// Depth of the still water (m above the floor). Default `1.0`.
    pub fn rest_depth(mut self, depth: Real) -> Self {
        self.rest_depth = depth;
        self
    }

    /// The knobs. Default [`ShallowWaterParameters::default`] (physical units, a game's water);
    /// [`ShallowWater::classic_pool`] starts from [`ShallowWaterParameters::classic`].
    pub fn parameters(mut self, params: ShallowWaterParameters) -> Self {
        self.params = params;
        self
    }

    /// Validates and builds still water at the rest depth.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming `nx`, `nz`,
    /// `spacing`, `rest_depth` or a parameter out of range;
    /// [`PliantError::NonFinite`](crate::PliantError::NonFinite) for a non-finite `origin`.
    pub fn build(self) -> Result<ShallowWater> {
        let grid = HeightGrid::new(self.nx, self.nz, self.spacing, self.origin)?;
        check_param("rest_depth", self.rest_depth, "finite and >= 0", |d| {
            d >= 0.0
        })?;
        self.params.validate()?;
        let n = grid.len();
        let h0 = self.rest_depth as f64;
        let state = WaterState {
            heights: vec![h0; n],
            previous: vec![h0; n],
        };
        let scratch = Scratch {
            next: vec![h0; n],
            warm: vec![0.0; n],
            offset: vec![0.0; n],
            level: vec![h0; n],
            ..Default::default()
        };
        let mut water = ShallowWater {
            grid,
            rest_depth: self.rest_depth,
            params: self.params,
            life: Lifecycle::new(&state),
            state,
            initial_sum: h0 * n as f64,
            dirty: false,
            buoyancy: Vec::new(),
            report: WaterReport::default(),
            scratch,
            sleep: Default::default(),
        };
        water.summarise();
        Ok(water)
    }
}

impl ShallowWater {
    /// Starts building a pool of `nx` by `nz` columns `spacing` metres apart.
    pub fn builder(nx: usize, nz: usize, spacing: Real) -> ShallowWaterBuilder {
        ShallowWaterBuilder {
            nx,
            nz,
            spacing,
            origin: Vector::ZERO,
            rest_depth: 1.0,
            params: ShallowWaterParameters::default(),
        }
    }

    /// The classic exercise's pool: 100 x 100 columns 0.1 m apart, x and z in `[-5, 4.9]`,
    /// water 1 m deep with its still surface at `y = 0` (floor at `y = -1`), the classic
    /// parameters ([`ShallowWaterParameters::classic`]: per wave step, at the classic 60 Hz).
    pub fn classic_pool() -> ShallowWaterBuilder {
        Self::builder(100, 100, 0.1)
            .origin(Vector::new(-5.0, -1.0, -5.0))
            .parameters(ShallowWaterParameters::classic())
    }
}
