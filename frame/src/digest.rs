//! The trajectory digest: the fingerprint by which two runs are the same run.

use sha2::{Digest, Sha256};

/// SHA-256 of the little-endian f64 bytes of x(t_k) at every frame, in order. The plant
/// process, the monitor and `hil sim` all compute it this way, so equal digests mean
/// bit-identical trajectories.
#[derive(Debug, Clone, Default)]
pub struct TrajectoryDigest(Sha256);

impl TrajectoryDigest {
    /// An empty digest.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add the state of the next frame.
    pub fn push(&mut self, state: &[f64]) {
        for v in state {
            self.0.update(v.to_le_bytes());
        }
    }

    /// The digest as 64 lowercase hex digits.
    pub fn hex(self) -> String {
        self.0
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}
