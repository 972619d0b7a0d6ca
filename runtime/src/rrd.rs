//! The recording file's settings that the launcher passes to the recorder: one type for
//! both, since `hil` does not link the recorder (nor rerun).

/// How the `.rrd` file's chunks are compressed (`hil --rrd-compression`, the recorder's
/// `--compression`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum RrdCompression {
    /// Not at all: about twice the size of LZ4, and about 40 % of its CPU time to encode,
    /// which matters beside the chain on two cores; `rerun rrd optimize` compresses a file
    /// afterwards.
    #[default]
    Off,
    /// LZ4, as rerun's own file sink writes.
    Lz4,
}

impl RrdCompression {
    /// The value as the command line spells it.
    pub fn arg(self) -> String {
        use clap::ValueEnum as _;
        self.to_possible_value()
            .expect("no variant is skipped")
            .get_name()
            .to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum as _;

    #[test]
    fn each_value_parses_back_from_its_spelling() {
        for c in RrdCompression::value_variants() {
            assert_eq!(RrdCompression::from_str(&c.arg(), false), Ok(*c));
        }
    }
}
