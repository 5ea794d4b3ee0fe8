use std::fmt;

/// Why nothing could be identified.
#[derive(Debug, Clone, PartialEq)]
pub enum IdentError {
    /// No log was given.
    NoLogs,
    /// A log without commands (or with fewer than the fits need).
    NoCommands { log: String, steps: usize },
    /// A log whose command times have no regular period.
    NoRate { log: String },
    /// Logs with commands and tracking logs (without) given together.
    MixedCommands { with: String, without: String },
    /// A tracking log with fewer reference samples than the fits need.
    ShortReference { log: String, samples: usize },
    /// The base vehicle's maximum thrust is below its weight.
    BaseCannotLift {
        base: String,
        max_thrust_n: f64,
        mass_kg: f64,
        weight_n: f64,
    },
    /// Every fit failed: each value and why.
    NothingIdentified { reasons: Vec<(String, String)> },
}

impl fmt::Display for IdentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IdentError::NoLogs => write!(f, "no logs to identify the vehicle from"),
            IdentError::NoCommands { log, steps } => write!(
                f,
                "{log}: {steps} commands (expected a command topic or columns with at least \
                 {} control steps: the vehicle is identified from its response to its commands)",
                crate::MIN_STEPS
            ),
            IdentError::NoRate { log } => write!(
                f,
                "{log}: the command times have no regular period (expected commands at a control rate)"
            ),
            IdentError::MixedCommands { with, without } => write!(
                f,
                "{without} has no commands (a tracking log) but {with} has: expected the logs \
                 of one identification all with commands or all without (the fits that need \
                 commands would see only some logs); identify them separately"
            ),
            IdentError::ShortReference { log, samples } => write!(
                f,
                "{log}: {samples} reference samples (a log without commands is identified at \
                 its reference's times: expected at least {})",
                crate::MIN_STEPS
            ),
            IdentError::BaseCannotLift {
                base,
                max_thrust_n,
                mass_kg,
                weight_n,
            } => write!(
                f,
                "the base vehicle {base}: its max_thrust_n {max_thrust_n} N cannot lift its \
                 mass_kg {mass_kg} kg (weight {weight_n:.4} N; expected max_thrust_n >= \
                 mass_kg * gravity_m_s2): correct the base's mass or thrust"
            ),
            IdentError::NothingIdentified { reasons } => {
                write!(f, "nothing could be identified from the logs:")?;
                for (what, why) in reasons {
                    write!(f, "\n  {what}: {why}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for IdentError {}
