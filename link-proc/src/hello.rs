//! The hello ([`runtime::hello`]): `link-proc hello` is the controller host's half; the
//! plant host's half is a queryable in [`crate::plant`].

use crate::zcfg::{self, Side, Tls};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

pub use runtime::hello::{FORMAT, Greeting, Hello, layouts};

/// `link-proc hello`.
#[derive(Debug, clap::Parser)]
#[command(name = "link-proc hello")]
pub struct HelloArgs {
    /// The plant host's link endpoint, `tcp/ADDR:PORT`.
    #[arg(long)]
    pub connect: String,
    /// Where to write `config.toml` (the run's scenario) and `hello.json`.
    #[arg(long)]
    pub out: PathBuf,
    /// Give up after this long [s].
    #[arg(long, default_value_t = 60.0)]
    pub timeout: f64,
    /// CA that signs the plant host's certificate (TLS).
    #[arg(long)]
    pub tls_ca: Option<PathBuf>,
    /// This host's certificate (mutual TLS).
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// This host's private key (mutual TLS).
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
}

impl HelloArgs {
    /// The TLS files, if TLS is on (a CA is given).
    pub fn tls(&self) -> Option<Tls> {
        self.tls_ca.as_ref().map(|ca| Tls {
            root_ca: Some(ca.clone()),
            certificate: self.tls_cert.clone(),
            private_key: self.tls_key.clone(),
            mutual: self.tls_cert.is_some(),
        })
    }
}

/// Why the hello failed; every case exits 2 (the run could not be joined as asked).
fn fail(line: String) -> ExitCode {
    runtime::complain!("error: link-proc hello: {line}");
    ExitCode::from(2)
}

/// Ask the plant host for the run until it answers or the timeout passes.
pub fn main(a: &HelloArgs) -> ExitCode {
    use zenoh::Wait;
    let ep = match scenario::LinkEndpoint::parse(&a.connect) {
        Ok(e) => e,
        Err(e) => return fail(format!("--connect {:?}: {e}", a.connect)),
    };
    if !(a.timeout > 0.0 && a.timeout <= 3600.0) {
        return fail(format!(
            "--timeout {}: allowed range (0, 3600] s",
            a.timeout
        ));
    }
    let tls = a.tls();
    let session = match zcfg::open(Side::Controller, &ep, tls.as_ref(), 1000) {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    let greeting = serde_json::to_string(&Greeting {
        host: zcfg::host_name(),
    })
    .unwrap_or_default();
    let until = Instant::now() + Duration::from_secs_f64(a.timeout);
    let mut refused = None;
    let hello = loop {
        if Instant::now() > until {
            let _ = session.close().wait();
            return fail(format!(
                "nobody answered at {} within {:.1} s{}",
                ep.zenoh(tls.is_some()),
                a.timeout,
                refused
                    .map(|r| format!(" ({r})"))
                    .unwrap_or_else(|| "; is `hil run --controller remote` running on the plant host, and the port reachable?".into())
            ));
        }
        let replies = match session
            .get(zcfg::KEY_HELLO)
            .payload(greeting.clone())
            .timeout(Duration::from_millis(500))
            .wait()
        {
            Ok(r) => r,
            Err(e) => return fail(zcfg::msg(e)),
        };
        let mut got = None;
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => {
                    let text = sample.payload().to_bytes();
                    match serde_json::from_slice::<Hello>(&text) {
                        Ok(h) if h.format == FORMAT => got = Some(h),
                        Ok(h) => {
                            refused = Some(format!(
                                "the plant host speaks {}, this link {FORMAT}",
                                h.format
                            ))
                        }
                        Err(e) => refused = Some(format!("an unreadable hello: {e}")),
                    }
                }
                Err(e) => {
                    refused = Some(format!(
                        "the plant host refused: {}",
                        String::from_utf8_lossy(&e.payload().to_bytes())
                    ))
                }
            }
        }
        if let Some(h) = got {
            break h;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let _ = session.close().wait();
    let ours = layouts();
    if hello.layouts != ours {
        let diff: Vec<String> = hello
            .layouts
            .iter()
            .filter(|t| !ours.contains(t))
            .map(|(n, s)| format!("{n} of {s} bytes"))
            .collect();
        return fail(format!(
            "the plant host's samples differ from this build's ({}): build both hosts from the same version",
            if diff.is_empty() {
                "other types".into()
            } else {
                diff.join(", ")
            }
        ));
    }
    if let Err(e) = std::fs::create_dir_all(&a.out) {
        return fail(format!("creating {}: {e}", a.out.display()));
    }
    let config = a.out.join("config.toml");
    if let Err(e) = std::fs::write(&config, &hello.scenario) {
        return fail(format!("writing {}: {e}", config.display()));
    }
    let path = a.out.join("hello.json");
    let text = serde_json::to_string_pretty(&hello).unwrap_or_default();
    if let Err(e) = std::fs::write(&path, text) {
        return fail(format!("writing {}: {e}", path.display()));
    }
    runtime::say!("hello: run {} from {}", hello.run_id, hello.plant_host);
    ExitCode::SUCCESS
}
