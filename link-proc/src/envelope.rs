//! What travels over Zenoh: a 32-byte envelope, then the sample's own bytes (header
//! included, so run id and frame are checked on the far side as on this one).

use ipc::Plain;

/// Marks a message of this link, version 1.
pub const MAGIC: [u8; 4] = *b"HIL1";

/// Size of the envelope [bytes].
pub const SIZE: usize = 32;

/// What a message carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Kind {
    /// A [`ipc::Measurement`], plant host -> controller host.
    Measurement = 1,
    /// A [`ipc::RunControl`], plant host -> controller host.
    Control = 2,
    /// A [`ipc::Command`], controller host -> plant host.
    Command = 3,
}

/// The envelope: kind, sequence number, and two durations measured on the sender's clock
/// (for a command: the controller host's link receipt of the measurement -> its send of
/// the command, and the controller -> link hop) [ns].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Envelope {
    /// What follows.
    pub kind: Kind,
    /// 1, 2, ... per direction; a jump is a gap.
    pub seq: u64,
    /// First duration [ns] (see the type's doc).
    pub a_ns: u64,
    /// Second duration [ns].
    pub b_ns: u64,
}

/// A message that is not one of this link's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Shorter than an envelope, or the wrong magic: not this link's, or another version.
    #[error("not a hil link message (version {MAGIC:?} expected)")]
    Foreign,
    /// An unknown kind.
    #[error("unknown message kind {0}")]
    Kind(u32),
    /// The sample's bytes have the wrong length for its kind.
    #[error("a {kind:?} of {len} bytes")]
    Length {
        /// The kind.
        kind: Kind,
        /// Bytes after the envelope.
        len: usize,
    },
}

/// The envelope and sample as one message.
pub fn encode<T: Plain>(e: &Envelope, sample: &T, buf: &mut Vec<u8>) {
    buf.clear();
    buf.extend_from_slice(&MAGIC);
    buf.extend_from_slice(&(e.kind as u32).to_le_bytes());
    buf.extend_from_slice(&e.seq.to_le_bytes());
    buf.extend_from_slice(&e.a_ns.to_le_bytes());
    buf.extend_from_slice(&e.b_ns.to_le_bytes());
    buf.extend_from_slice(sample.as_bytes());
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut x = [0u8; 8];
    x.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(x)
}

/// Split a message into its envelope and sample bytes.
pub fn decode(msg: &[u8]) -> Result<(Envelope, &[u8]), DecodeError> {
    if msg.len() < SIZE || msg[..4] != MAGIC {
        return Err(DecodeError::Foreign);
    }
    let mut k = [0u8; 4];
    k.copy_from_slice(&msg[4..8]);
    let kind = match u32::from_le_bytes(k) {
        1 => Kind::Measurement,
        2 => Kind::Control,
        3 => Kind::Command,
        other => return Err(DecodeError::Kind(other)),
    };
    let e = Envelope {
        kind,
        seq: u64_at(msg, 8),
        a_ns: u64_at(msg, 16),
        b_ns: u64_at(msg, 24),
    };
    Ok((e, &msg[SIZE..]))
}

/// The sample of a decoded message, checked for its kind's length.
pub fn sample<T: Plain>(kind: Kind, bytes: &[u8]) -> Result<T, DecodeError> {
    T::from_bytes(bytes).ok_or(DecodeError::Length {
        kind,
        len: bytes.len(),
    })
}

/// Sequence numbers of one direction: counts what came and what is missing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Sequence {
    last: u64,
    /// Messages received.
    pub received: u64,
    /// Messages missing between received ones.
    pub gaps: u64,
}

impl Sequence {
    /// Account for message `seq`.
    pub fn saw(&mut self, seq: u64) {
        if seq > self.last + 1 {
            self.gaps += seq - self.last - 1;
        }
        self.last = self.last.max(seq);
        self.received += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc::Command;

    #[test]
    fn a_message_round_trips_and_foreign_ones_are_refused() {
        let c = Command {
            command: [1.0, 2.0, 3.0, 4.0],
            ..Command::default()
        };
        let e = Envelope {
            kind: Kind::Command,
            seq: 7,
            a_ns: 11,
            b_ns: 13,
        };
        let mut buf = Vec::new();
        encode(&e, &c, &mut buf);
        let (e2, rest) = decode(&buf).unwrap();
        assert_eq!(e2, e);
        assert_eq!(sample::<Command>(e2.kind, rest).unwrap(), c);
        assert_eq!(decode(b"nope").unwrap_err(), DecodeError::Foreign);
        assert!(sample::<Command>(Kind::Command, &rest[1..]).is_err());
        buf[4] = 9;
        assert_eq!(decode(&buf).unwrap_err(), DecodeError::Kind(9));
    }

    #[test]
    fn gaps_are_counted() {
        let mut s = Sequence::default();
        for q in [1, 2, 5, 6] {
            s.saw(q);
        }
        assert_eq!((s.received, s.gaps), (4, 2));
    }
}
