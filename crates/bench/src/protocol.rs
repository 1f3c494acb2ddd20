//! What a crash does to a test run.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// How a test run treats a crash.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Protocol {
    /// The paper's protocol (and the reference code's): a crash puts the robot back at its
    /// previous pose and the run goes on. "Collision" counts runs with at least one crash, and
    /// such a run can still reach the goal.
    Paper,
    /// The first crash ends the run, which then neither succeeds nor times out.
    Strict,
}

impl Protocol {
    /// Both protocols, the paper's first.
    pub const ALL: [Protocol; 2] = [Protocol::Paper, Protocol::Strict];

    /// The lowercase name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Paper => "paper",
            Protocol::Strict => "strict",
        }
    }

    /// Whether a run under this protocol ends at its first crash.
    pub fn ends_at_first_crash(self) -> bool {
        matches!(self, Protocol::Strict)
    }
}

impl fmt::Display for Protocol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A protocol name that is neither `paper` nor `strict`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown protocol `{0}` (expected `paper` or `strict`)")]
pub struct UnknownProtocol(pub String);

impl FromStr for Protocol {
    type Err = UnknownProtocol;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Protocol::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| UnknownProtocol(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for p in Protocol::ALL {
            assert_eq!(p.name().parse::<Protocol>(), Ok(p));
            assert_eq!(serde_json::to_string(&p).unwrap(), format!("\"{p}\""));
        }
        assert!("Paper".parse::<Protocol>().is_err());
        assert!(Protocol::Strict.ends_at_first_crash());
        assert!(!Protocol::Paper.ends_at_first_crash());
    }
}
