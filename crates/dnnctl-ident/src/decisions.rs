//! The vehicle file as the fits decide it, key by key: each decided value with how it was
//! decided ([`Status`]) and its source, and for each value left undecided the reason, so
//! that every key the data cannot determine ends up as the base's with that reason.

use std::fmt;

use dnnctl_sim::vehicle::{in_range, Vehicle, KEYS};
use serde::Serialize;

/// How a value of the vehicle file was decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Fitted to the logs.
    Identified,
    /// Read off the logs (a rate, the largest command).
    Seen,
    /// The base vehicle's: not determined by the data.
    Base,
}

impl Status {
    /// `identified`, `seen` or `base`, as in the JSON report.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Identified => "identified",
            Status::Seen => "seen",
            Status::Base => "base",
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How a value of the vehicle file was decided.
#[derive(Debug, Clone, Serialize)]
pub struct Decided {
    pub key: &'static str,
    pub value: Vec<f64>,
    pub status: Status,
    pub source: String,
}

/// The vehicle being decided: the base's values replaced one key at a time.
pub(crate) struct Decisions<'a> {
    pub base: &'a Vehicle,
    pub vehicle: Vehicle,
    /// In the order decided (sorted into the vehicle file's order by [`Decisions::finish`]).
    pub values: Vec<Decided>,
    /// What could not be identified, and why, in the order found.
    pub not_identified: Vec<(String, String)>,
}

impl<'a> Decisions<'a> {
    pub fn new(base: &'a Vehicle) -> Decisions<'a> {
        Decisions {
            base,
            vehicle: base.clone(),
            values: Vec::new(),
            not_identified: Vec::new(),
        }
    }

    /// Sets `key` to `value`, unless a number of it is outside the key's range (the error
    /// says so; the vehicle is then left as it was).
    pub fn set(
        &mut self,
        key: &'static str,
        value: Vec<f64>,
        status: Status,
        source: String,
    ) -> Result<(), String> {
        let k = KEYS.iter().find(|k| k.name == key).expect("a vehicle key");
        if let Some(bad) = value.iter().find(|v| !in_range(k, **v)) {
            return Err(format!("the fit gives {bad}, outside the key's range"));
        }
        self.vehicle.set(key, value.clone(), source.clone());
        self.values.push(Decided {
            key,
            value,
            status,
            source,
        });
        Ok(())
    }

    /// [`Decisions::set`] as identified when `gate` passed, else (or when a number is
    /// outside the key's range) noting the key as not identified with the reason: the
    /// base's value then stands.
    pub fn set_gated(
        &mut self,
        key: &'static str,
        value: Vec<f64>,
        source: String,
        gate: Result<(), String>,
    ) {
        if let Err(why) = gate.and_then(|()| self.set(key, value, Status::Identified, source)) {
            self.note(key, why);
        }
    }

    /// Notes that `key` could not be identified, and why.
    pub fn note(&mut self, key: impl Into<String>, why: impl Into<String>) {
        self.not_identified.push((key.into(), why.into()));
    }

    /// [`Decisions::note`] for each of `keys`, with one reason.
    pub fn note_all(&mut self, keys: &[&str], why: &str) {
        for k in keys {
            self.note(*k, why);
        }
    }

    /// Every key not decided set to the base's (with the reason noted, or that kinematics
    /// and commands do not determine it), and the values in the vehicle file's key order.
    pub fn finish(&mut self) {
        let base_name = &self.base.name;
        let decided: Vec<&'static str> = self.values.iter().map(|d| d.key).collect();
        for k in KEYS.iter().filter(|k| !decided.contains(&k.name)) {
            let why = self
                .not_identified
                .iter()
                .find(|(key, _)| key == k.name)
                .map_or_else(
                    || "not identifiable from kinematics and commands".to_string(),
                    |(_, w)| w.clone(),
                );
            let b = &self.base.values[k.name];
            let source = format!(
                "base ({base_name}), not identified: {why}. Base source: {}",
                b.source
            );
            self.vehicle.set(k.name, b.value.clone(), source.clone());
            self.values.push(Decided {
                key: k.name,
                value: b.value.clone(),
                status: Status::Base,
                source,
            });
        }
        self.values
            .sort_by_key(|d| KEYS.iter().position(|k| k.name == d.key));
    }
}
