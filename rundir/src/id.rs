//! The run's identity, as every file and process names it.

/// A run's identity: 64 bits, written as exactly 16 lower-case hex digits wherever it
/// appears (file names, the processes' argv, `summary.json`, `attach.json`, the link's
/// hello), so the one parser here reads what every writer wrote. Samples carry it as a
/// plain `u64` (`ipc::Header::run_id`: their layout is a C contract).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RunId(u64);

/// A text that is not a run id.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("not a run id: {text:?} (16 hex digits expected)")]
pub struct RunIdError {
    /// The text refused.
    pub text: String,
}

impl RunId {
    /// The run id `raw`.
    pub const fn new(raw: u64) -> Self {
        Self(raw)
    }

    /// Its 64 bits, as samples carry them.
    pub const fn get(self) -> u64 {
        self.0
    }
}

impl std::fmt::Display for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:016x}", self.0)
    }
}

impl std::str::FromStr for RunId {
    type Err = RunIdError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let refuse = || RunIdError { text: s.into() };
        if s.len() != 16 || !s.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(refuse());
        }
        u64::from_str_radix(s, 16).map(Self).map_err(|_| refuse())
    }
}

impl serde::Serialize for RunId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for RunId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_id_reads_back_what_it_writes_and_nothing_else() {
        let id = RunId::new(0x00ab_cdef_0123_4567);
        assert_eq!(id.to_string(), "00abcdef01234567");
        assert_eq!("00abcdef01234567".parse(), Ok(id));
        assert_eq!("00ABCDEF01234567".parse(), Ok(id));
        for bad in [
            "",
            "ab",
            "00abcdef012345678",
            "+0abcdef01234567",
            "00abcdef0123456g",
        ] {
            assert!(bad.parse::<RunId>().is_err(), "{bad:?}");
        }
        let json = serde_json::to_string(&id).unwrap();
        assert_eq!(json, "\"00abcdef01234567\"");
        assert_eq!(serde_json::from_str::<RunId>(&json).unwrap(), id);
        assert!(serde_json::from_str::<RunId>("\"xyz\"").is_err());
    }
}
