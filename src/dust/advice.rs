//! Run-time advice: each dust method checks its validity criterion on the live particles, and
//! the run warns, naming the criterion, the fraction of particles outside it and the method to
//! use instead.

use crate::dust::DustMethod;

/// How many particles were outside the method's range at one evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Advice {
    pub method: DustMethod,
    /// Particles outside the criterion.
    pub outside: usize,
    /// Particles checked.
    pub counted: usize,
}

impl Advice {
    pub fn fraction(&self) -> f64 {
        if self.counted == 0 {
            0.0
        } else {
            self.outside as f64 / self.counted as f64
        }
    }

    /// The criterion, as the warning states it.
    pub fn criterion(&self) -> &'static str {
        match self.method {
            DustMethod::OneFluid => {
                "one-fluid dust (terminal-velocity approximation) needs the stopping time shorter \
                 than the sound-crossing time of a kernel, t_s < h/c_s (Laibe & Price 2014)"
            }
            DustMethod::TwoFluid => {
                "two-fluid dust needs the stopping length resolved, h < c_s t_s (Laibe & Price \
                 2012a), or the drag over-damps the gas"
            }
        }
    }

    /// The method to use where this one fails.
    pub fn alternative(&self) -> &'static str {
        match self.method {
            DustMethod::OneFluid => {
                "these grains are too large for it: use dust.method = \"two-fluid\", or turn on \
                 dust.flux_limiter to keep their flux bounded"
            }
            DustMethod::TwoFluid => {
                "these grains are too small for the resolution: use more particles, or \
                 dust.method = \"one-fluid\""
            }
        }
    }

    /// The warning, when any particle is outside the criterion.
    pub fn message(&self) -> Option<String> {
        (self.outside > 0).then(|| {
            format!(
                "{}; {:.1}% of the particles ({} of {}) are outside it; {}",
                self.criterion(),
                100.0 * self.fraction(),
                self.outside,
                self.counted,
                self.alternative()
            )
        })
    }
}

/// Decides when to warn: the first time any particle is outside the criterion, and again each
/// time the fraction outside has doubled since the last warning (so a run logs a few lines, not
/// one per step).
#[derive(Clone, Copy, Debug, Default)]
pub struct AdviceLog {
    /// The fraction at the last warning (0: none yet).
    warned: f64,
    /// The largest fraction seen in the run, for the summary.
    pub worst: Advice,
}

impl AdviceLog {
    /// Records `advice`; returns the warning to log now, if any.
    pub fn record(&mut self, advice: Advice) -> Option<String> {
        if advice.fraction() > self.worst.fraction() || self.worst.counted == 0 {
            self.worst = advice;
        }
        let f = advice.fraction();
        if f > 0.0 && (self.warned == 0.0 || f >= 2.0 * self.warned) {
            self.warned = f;
            return advice.message();
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warns_first_time_and_on_doubling_only() {
        let mut log = AdviceLog::default();
        let a = |outside| Advice {
            method: DustMethod::OneFluid,
            outside,
            counted: 100,
        };
        assert!(log.record(a(0)).is_none());
        let m = log.record(a(3)).expect("first warning");
        assert!(m.contains("t_s < h/c_s") && m.contains("3.0%") && m.contains("two-fluid"));
        assert!(log.record(a(5)).is_none());
        assert!(log.record(a(6)).is_some());
        assert!(log.record(a(2)).is_none());
        assert_eq!(log.worst.outside, 6);
    }
}
