//! The link's hello: before a run starts, the controller host asks the plant host's link
//! for the run (its id, its resolved scenario, the sample layouts), so both sides fly the
//! same scenario and speak the same wire format. One schema for the three that touch it:
//! the plant host's link answers with it, `link-proc hello` writes it to `hello.json`, and
//! `hil controller` reads that file.

use ipc::RunId;
use serde::{Deserialize, Serialize};

/// The format tag of [`Hello`].
pub const FORMAT: &str = "hil-link-hello/1";

/// The plant host's answer (and `hello.json` on the controller host).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// Always [`FORMAT`].
    pub format: String,
    /// The run id.
    pub run_id: RunId,
    /// The run's resolved scenario (TOML).
    pub scenario: String,
    /// The plant host's name.
    pub plant_host: String,
    /// `(iceoryx2 type name, size)` of every sample type, to refuse a different build.
    pub layouts: Vec<(String, usize)>,
}

/// What the controller host says of itself when it asks.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Greeting {
    /// Its host name.
    pub host: String,
}

/// The sample layouts of this build.
pub fn layouts() -> Vec<(String, usize)> {
    ipc::layout::layouts()
        .into_iter()
        .map(|l| (l.type_name.to_string(), l.size))
        .collect()
}
