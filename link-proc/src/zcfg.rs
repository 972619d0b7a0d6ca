//! The Zenoh session of either side: peer to peer over one TCP (or TLS) endpoint, the plant
//! host listening and the controller host connecting, with scouting off so two rigs on one
//! network never find each other by themselves.

use scenario::LinkEndpoint;
use std::path::PathBuf;

/// Key of the plant host -> controller host messages (measurements, run control).
pub const KEY_DOWN: &str = "hil/link/down";
/// Key of the controller host -> plant host messages (commands).
pub const KEY_UP: &str = "hil/link/up";
/// The plant host's queryable: the run's hello (scenario, run id).
pub const KEY_HELLO: &str = "hil/link/hello";
/// Liveliness token of the plant host's link.
pub const ALIVE_PLANT: &str = "hil/link/alive/plant";
/// Liveliness token of the controller host's link, declared once its controller is
/// connected (the plant host opens its ports only then).
pub const ALIVE_CONTROLLER: &str = "hil/link/alive/controller";

/// TLS files of one side.
#[derive(Debug, Clone, Default)]
pub struct Tls {
    /// CA that signs the other side's certificate.
    pub root_ca: Option<PathBuf>,
    /// This side's certificate.
    pub certificate: Option<PathBuf>,
    /// This side's private key.
    pub private_key: Option<PathBuf>,
    /// Listener: require a client certificate.
    pub mutual: bool,
}

/// Which side opens the session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Listens.
    Plant,
    /// Connects.
    Controller,
}

fn json_path(p: &std::path::Path) -> String {
    serde_json::to_string(&p.display().to_string()).unwrap_or_else(|_| "\"\"".into())
}

/// The Zenoh configuration of `side` (json5 text, as Zenoh documents its keys).
pub fn config_text(side: Side, ep: &LinkEndpoint, tls: Option<&Tls>, lease_ms: u64) -> String {
    let endpoint = serde_json::to_string(&ep.zenoh(tls.is_some())).unwrap_or_default();
    let (listen, connect) = match side {
        Side::Plant => (format!("[{endpoint}]"), "[]".to_string()),
        Side::Controller => ("[]".to_string(), format!("[{endpoint}]")),
    };
    let mut tls_keys = Vec::new();
    if let Some(t) = tls {
        if let Some(ca) = &t.root_ca {
            tls_keys.push(format!("root_ca_certificate: {}", json_path(ca)));
        }
        let (cert, key) = match side {
            Side::Plant => ("listen_certificate", "listen_private_key"),
            Side::Controller => ("connect_certificate", "connect_private_key"),
        };
        if let Some(c) = &t.certificate {
            tls_keys.push(format!("{cert}: {}", json_path(c)));
        }
        if let Some(k) = &t.private_key {
            tls_keys.push(format!("{key}: {}", json_path(k)));
        }
        // Both ends must say so: the connecting side sends its certificate only then.
        tls_keys.push(format!("enable_mtls: {}", t.mutual));
    }
    format!(
        "{{ mode: \"peer\",
           listen: {{ endpoints: {listen} }},
           connect: {{ endpoints: {connect}, exit_on_failure: false,
                       retry: {{ period_init_ms: 50, period_max_ms: 200, period_increase_factor: 1.5 }} }},
           scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
           transport: {{ link: {{ tx: {{ lease: {lease_ms}, keep_alive: 4 }},
                                  tls: {{ {} }} }} }} }}",
        tls_keys.join(", ")
    )
}

/// Zenoh's error text without the source location it appends (" at <file>:<line>").
pub fn msg(e: impl std::fmt::Display) -> String {
    let s = e.to_string();
    match s.find(" at /") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}

/// Open the session of `side`.
pub fn open(
    side: Side,
    ep: &LinkEndpoint,
    tls: Option<&Tls>,
    lease_ms: u64,
) -> Result<zenoh::Session, String> {
    use zenoh::Wait;
    let text = config_text(side, ep, tls, lease_ms);
    let config =
        zenoh::Config::from_json5(&text).map_err(|e| format!("link configuration: {}", msg(e)))?;
    zenoh::open(config).wait().map_err(|e| {
        let what = match side {
            Side::Plant => "listening on",
            Side::Controller => "connecting to",
        };
        format!("{what} {}: {}", ep.zenoh(tls.is_some()), msg(e))
    })
}

/// This machine's host name.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown-host".into())
}

/// A subscriber (of samples or of liveliness tokens) with Zenoh's default FIFO queue.
pub type FifoSub =
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;
