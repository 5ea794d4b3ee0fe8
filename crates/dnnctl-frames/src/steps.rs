//! The controller's view of a flight at its control steps, in runs without a gap.
//!
//! `ingest` resamples a log into these runs (the nets' training samples are taken from
//! them) and `identify` fits the log's PID on the same runs, so both see one shape.

/// A run of consecutive control steps without a dropout: at each step the error and its
/// rate in the heading frame ([`crate::rotation::world_to_heading`]) and the command.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ControlSegment {
    /// Time of each step, s.
    pub t_s: Vec<f64>,
    /// Reference minus measured position in the heading frame, m.
    pub e_m: Vec<[f64; 3]>,
    /// Its rate, m/s.
    pub edot_m_s: Vec<[f64; 3]>,
    /// The command per axis: `[pitch, roll, vertical velocity]` (rad, rad, m/s); empty in a
    /// tracking log's segments (a log without commands: its steps are the reference's).
    pub u: Vec<[f64; 3]>,
}

impl ControlSegment {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether the run has no step.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
}
