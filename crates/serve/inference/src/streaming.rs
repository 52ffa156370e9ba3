//! The streaming predictor.

use std::collections::{BTreeMap, VecDeque};
use std::sync::Arc;

use burn::tensor::Tensor;
use pia_model::{AdaptiveScale, CnnLstmPredictor, PAST, Prediction, ResidualBase, SCALARS, WindowBatch};
use thiserror::Error;

/// A frame that cannot be used (counted, the robot's window is kept).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InferenceError {
    /// A grid of the wrong size.
    #[error("robot {robot}: grid has {found} cells, the model expects {expected}")]
    GridSize {
        /// The robot.
        robot: String,
        /// Cells given.
        found: usize,
        /// Cells expected.
        expected: usize,
    },
    /// A NaN or infinite value.
    #[error("robot {robot}: non-finite value in the frame at {stamp_ns} ns")]
    NotFinite {
        /// The robot.
        robot: String,
        /// The frame's stamp.
        stamp_ns: u64,
    },
    /// Older than the robot's newest frame.
    #[error("robot {robot}: frame at {stamp_ns} ns is older than the newest ({newest_ns} ns)")]
    OutOfOrder {
        /// The robot.
        robot: String,
        /// The frame's stamp.
        stamp_ns: u64,
        /// The newest kept.
        newest_ns: u64,
    },
    /// The model failed.
    #[error("model")]
    Model(#[source] ModelFailure),
    /// A window that is not one (its length; no prediction came of it).
    #[error("window: {0}")]
    Window(String),
}

/// A model error shared by the clones of an [`InferenceError`] (it keeps the
/// model's error, and what caused it, as its sources).
#[derive(Debug, Clone)]
pub struct ModelFailure(pub Arc<pia_model::ModelError>);

impl PartialEq for ModelFailure {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0) || self.0.to_string() == other.0.to_string()
    }
}

impl std::fmt::Display for ModelFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for ModelFailure {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

impl From<pia_model::ModelError> for InferenceError {
    fn from(e: pia_model::ModelError) -> Self {
        InferenceError::Model(ModelFailure(Arc::new(e)))
    }
}

/// One 10 Hz frame of a robot, as the training windows build it.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    /// Stamp of the newest input of the frame [ns].
    pub stamp_ns: u64,
    /// The local occupancy grid, `cells × cells`, 0 or 1.
    pub grid: &'a [f32],
    /// Raw scalars, in the window contract's [`Feature`](pia_window::Feature) order.
    pub scalars: [f32; SCALARS],
    /// The optional inputs, raw, in [`pia_window::input_names`] order (empty for a model
    /// without them).
    pub inputs: &'a [f32],
}

#[derive(Debug, Clone)]
struct Frame {
    stamp_ns: u64,
    features: Vec<f32>,
    /// The frame's scalars and then its optional inputs, normalised (the predictor's width).
    values_norm: Vec<f32>,
    force: [f32; 2],
}

/// Counts of what happened to the inputs (never silent).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StreamStats {
    /// Frames encoded.
    pub frames: u64,
    /// Frames rejected (size, NaN, order).
    pub rejected: u64,
    /// Predictions made.
    pub predictions: u64,
    /// Robots forgotten after going quiet.
    pub forgotten: u64,
}

/// Per-robot streaming windows over one CNN-LSTM, each robot's covariances
/// calibrated online from its own truths ([`AdaptiveScale`]: every frame's human
/// force is the truth of the predictions made one to ten frames before it).
#[derive(Debug)]
pub struct StreamingPredictor {
    predictor: CnnLstmPredictor,
    cells: usize,
    feature_dim: usize,
    /// The optional inputs' statistics (`None`: a model without them).
    input_norm: Option<pia_window::InputNormalisation>,
    robots: BTreeMap<String, VecDeque<Frame>>,
    adaptation: BTreeMap<String, AdaptiveScale>,
    adaptation_rate: f64,
    stats: StreamStats,
}

impl StreamingPredictor {
    /// Serves `predictor` (its normalisation comes with it) for grids of `cells × cells`.
    pub fn new(predictor: CnnLstmPredictor, cells: usize) -> Self {
        let probe = Tensor::<4>::zeros([1, 1, cells, cells], predictor.device());
        let [_, feature_dim] = predictor.model().encode_frames(probe).dims();
        Self {
            predictor,
            cells,
            feature_dim,
            input_norm: None,
            robots: BTreeMap::new(),
            adaptation: BTreeMap::new(),
            adaptation_rate: pia_model::ADAPTATION_RATE,
            stats: StreamStats::default(),
        }
    }

    /// The same predictor for a network that reads optional inputs beside each frame's
    /// scalars, normalised with `norm` (the model's training statistics; `None`: none).
    ///
    /// # Errors
    /// [`InferenceError::Window`] when the network reads another number of values a frame.
    pub fn with_inputs(mut self, norm: Option<pia_window::InputNormalisation>) -> Result<Self, InferenceError> {
        let width = SCALARS + norm.as_ref().map_or(0, pia_window::InputNormalisation::width);
        let reads = self.predictor.model().scalar_inputs();
        if reads != width {
            return Err(InferenceError::Window(format!("the network reads {reads} values a frame, the frames give {width}")));
        }
        self.input_norm = norm;
        self.robots.clear();
        Ok(self)
    }

    /// Values per frame the network reads: the [`SCALARS`] scalars and the optional inputs.
    pub fn width(&self) -> usize {
        SCALARS + self.input_width()
    }

    fn input_width(&self) -> usize {
        self.input_norm.as_ref().map_or(0, pia_window::InputNormalisation::width)
    }

    /// The same predictor with each robot's covariances adapted at `rate` (0: the
    /// model's own calibration, never adapted; [`pia_model::ADAPTATION_RATE`] by default).
    pub fn with_adaptation_rate(mut self, rate: f64) -> Self {
        self.adaptation_rate = rate;
        self.adaptation.clear();
        self
    }

    /// The factor each horizon step's covariance of `robot` is multiplied by now
    /// (`None` for a robot without frames).
    pub fn covariance_scale(&self, robot: &str) -> Option<[f64; pia_model::HORIZON]> {
        self.adaptation.get(robot).map(AdaptiveScale::scale)
    }

    /// What happened so far.
    pub fn stats(&self) -> StreamStats {
        self.stats
    }

    /// Robots with at least one frame.
    pub fn robots(&self) -> Vec<String> {
        self.robots.keys().cloned().collect()
    }

    /// True if the robot has a full 2 s window.
    pub fn ready(&self, robot: &str) -> bool {
        self.robots.get(robot).is_some_and(|w| w.len() == PAST)
    }

    /// Encodes one new frame of `robot` given as a dense grid (its convolutions run
    /// once, here).
    pub fn push_frame(&mut self, robot: &str, frame: &FrameInput<'_>) -> Result<(), InferenceError> {
        if frame.grid.len() != self.cells * self.cells {
            let expected = self.cells * self.cells;
            return self.reject(InferenceError::GridSize { robot: robot.into(), found: frame.grid.len(), expected });
        }
        if frame.grid.iter().any(|v| !v.is_finite()) {
            return self.reject(InferenceError::NotFinite { robot: robot.into(), stamp_ns: frame.stamp_ns });
        }
        self.push_checked(robot, frame.stamp_ns, frame.scalars, frame.inputs, |p, cells| p.encode_grid(frame.grid, cells))
    }

    /// Encodes one new frame of `robot` given as its occupied cells (`ix · cells + iy`),
    /// as the service rasterises a scan: no dense grid is built on the CPU path.
    pub fn push_occupied(
        &mut self,
        robot: &str,
        stamp_ns: u64,
        occupied: &[usize],
        scalars: [f32; SCALARS],
    ) -> Result<(), InferenceError> {
        self.push_occupied_with(robot, stamp_ns, occupied, scalars, &[])
    }

    /// [`push_occupied`](Self::push_occupied) with the frame's optional inputs, raw (the
    /// model's, in [`pia_window::input_names`] order).
    ///
    /// # Errors
    /// As [`push_occupied`](Self::push_occupied); [`InferenceError::Window`] for inputs
    /// of another number than the model's.
    pub fn push_occupied_with(
        &mut self,
        robot: &str,
        stamp_ns: u64,
        occupied: &[usize],
        scalars: [f32; SCALARS],
        inputs: &[f32],
    ) -> Result<(), InferenceError> {
        let expected = self.cells * self.cells;
        if let Some(&c) = occupied.iter().find(|&&c| c >= expected) {
            return self.reject(InferenceError::GridSize { robot: robot.into(), found: c + 1, expected });
        }
        self.push_checked(robot, stamp_ns, scalars, inputs, |p, cells| p.encode_occupied(occupied, cells))
    }

    fn reject(&mut self, e: InferenceError) -> Result<(), InferenceError> {
        self.stats.rejected += 1;
        Err(e)
    }

    fn push_checked(
        &mut self,
        robot: &str,
        stamp_ns: u64,
        scalars: [f32; SCALARS],
        inputs: &[f32],
        encode: impl FnOnce(&CnnLstmPredictor, usize) -> Result<Vec<f32>, pia_model::ModelError>,
    ) -> Result<(), InferenceError> {
        if inputs.len() != self.input_width() {
            let (given, wanted) = (inputs.len(), self.input_width());
            return self.reject(InferenceError::Window(format!(
                "robot {robot}: a frame with {given} optional inputs, the model reads {wanted}"
            )));
        }
        if scalars.iter().chain(inputs).any(|v| !v.is_finite()) {
            return self.reject(InferenceError::NotFinite { robot: robot.into(), stamp_ns });
        }
        if let Some(newest) = self.robots.get(robot).and_then(|w| w.back())
            && stamp_ns <= newest.stamp_ns
        {
            let newest_ns = newest.stamp_ns;
            return self.reject(InferenceError::OutOfOrder { robot: robot.into(), stamp_ns, newest_ns });
        }
        // The convolutions run once per frame, here (on the CPU, the packed host path).
        let features = encode(&self.predictor, self.cells)?;
        let mut values_norm = Vec::with_capacity(self.width());
        values_norm.extend_from_slice(&self.predictor.norm().apply(&scalars));
        if let Some(n) = &self.input_norm {
            values_norm.resize(SCALARS + n.width(), 0.0);
            n.apply_into(inputs, &mut values_norm[SCALARS..]);
        }
        let w = self.robots.entry(robot.to_string()).or_default();
        if w.len() == PAST {
            w.pop_front();
        }
        let force = pia_window::pair_of(&scalars, pia_window::HUMAN_FORCE);
        w.push_back(Frame { stamp_ns, features, values_norm, force });
        // A robot's adaptation is made with its first frame (the name is copied once, not every frame).
        if !self.adaptation.contains_key(robot) {
            let a = AdaptiveScale::new(self.adaptation_rate, (pia_window::DT_S * 1e9) as u64, 0.9);
            self.adaptation.insert(robot.to_string(), a);
        }
        if let Some(a) = self.adaptation.get_mut(robot) {
            a.observed(stamp_ns, force);
        }
        self.stats.frames += 1;
        Ok(())
    }

    /// Predicts every ready robot among `robots` in one batched LSTM pass; robots
    /// without a full window are skipped. Returns `(robot, newest stamp, prediction)`.
    pub fn predict(&mut self, robots: &[&str]) -> Result<Vec<(String, u64, Prediction)>, InferenceError> {
        let ready: Vec<(&str, &VecDeque<Frame>)> =
            robots.iter().filter_map(|r| self.robots.get(*r).filter(|w| w.len() == PAST).map(|w| (*r, w))).collect();
        if ready.is_empty() {
            return Ok(Vec::new());
        }
        let b = ready.len();
        let width = self.width();
        let d = self.feature_dim + width;
        let mut feats = Vec::with_capacity(b * PAST * d);
        let mut past_force = Vec::with_capacity(b * PAST * 2);
        // Only a residual over the linear model reads the scalars again when decoding.
        let over_linear = self.predictor.residual_base() == ResidualBase::Linear;
        let mut scalars = Vec::with_capacity(if over_linear { b * PAST * width } else { 0 });
        for (_, w) in &ready {
            for f in w.iter() {
                feats.extend_from_slice(&f.features);
                feats.extend_from_slice(&f.values_norm);
                if over_linear {
                    scalars.extend_from_slice(&f.values_norm);
                }
                past_force.extend_from_slice(&f.force);
            }
        }
        let (values, k) = self.predictor.forward_features(feats, b)?;
        let view = WindowBatch {
            cells: None,
            batch: b,
            map_cells: self.cells,
            maps: &[],
            scalars: &scalars,
            width,
            past_force: &past_force,
        };
        let preds = self.predictor.decode(values, &view, k)?;
        self.stats.predictions += b as u64;
        let adaptation = &mut self.adaptation;
        Ok(ready
            .iter()
            .zip(preds)
            .map(|((r, w), mut p)| {
                let stamp = w.back().map_or(0, |f| f.stamp_ns);
                if let Some(a) = adaptation.get_mut(*r) {
                    a.predicted(stamp, &mut p, None);
                }
                (r.to_string(), stamp, p)
            })
            .collect())
    }

    /// Forgets `robot`'s window (after a gap: windows never span one); its
    /// covariance adaptation is kept (the same partner, the same run).
    pub fn forget(&mut self, robot: &str) {
        self.robots.remove(robot);
    }

    /// Forgets `robot` whole: its window and its covariance adaptation (a new run).
    pub fn reset(&mut self, robot: &str) {
        self.robots.remove(robot);
        self.adaptation.remove(robot);
    }

    /// Forgets robots whose newest frame is older than `now_ns − timeout_ns`.
    pub fn forget_quiet(&mut self, now_ns: u64, timeout_ns: u64) -> Vec<String> {
        let quiet: Vec<String> = self
            .robots
            .iter()
            .filter(|(_, w)| w.back().is_none_or(|f| now_ns.saturating_sub(f.stamp_ns) > timeout_ns))
            .map(|(r, _)| r.clone())
            .collect();
        for r in &quiet {
            self.reset(r);
        }
        self.stats.forgotten += quiet.len() as u64;
        quiet
    }
}
