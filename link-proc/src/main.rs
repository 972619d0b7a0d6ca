//! `link-proc`: the link between the plant host and a controller on another host, over
//! Zenoh. On the plant host it stands in the controller's place (`hil run --controller
//! remote`): it forwards each measurement and the run control to the controller host and
//! publishes the commands that come back, timing each round trip. On the controller host
//! (`hil controller`) it does the mirror image. `link-proc hello` is the controller host's
//! first step: it fetches the run's scenario from the plant host.

mod envelope;
mod far;
mod hello;
mod plant;
mod shared;
mod zcfg;

use clap::Parser;
use runtime::{Ctx, Outcome, Process, ProcessError};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of the controller host's side, beyond the common ones.
#[derive(Debug, Clone, clap::Args)]
struct LinkArgs {
    /// Controller host: the plant host's endpoint to connect to (absent: this is the
    /// plant host's side, listening on the scenario's `pipeline.link.endpoint`).
    #[arg(long)]
    connect: Option<String>,
    /// CA that signs the plant host's certificate (TLS).
    #[arg(long)]
    tls_ca: Option<PathBuf>,
    /// This host's certificate (mutual TLS).
    #[arg(long)]
    tls_cert: Option<PathBuf>,
    /// This host's private key (mutual TLS).
    #[arg(long)]
    tls_key: Option<PathBuf>,
}

fn main() -> ExitCode {
    // Zenoh's own diagnostics, when asked for (`RUST_LOG=zenoh=debug`): to stderr, which
    // the launcher keeps in `DIR/logs/link-proc.log`.
    zenoh::try_init_log_from_env();
    let mut argv = std::env::args_os();
    if argv.nth(1).is_some_and(|a| a == "hello") {
        let args = std::env::args_os().skip(1);
        return match hello::HelloArgs::try_parse_from(args) {
            Ok(a) => hello::main(&a),
            Err(e) => {
                let _ = e.print();
                ExitCode::from(2)
            }
        };
    }
    runtime::main_with::<LinkArgs>(Process::Link, run)
}

fn run(ctx: &mut Ctx, a: &LinkArgs) -> Result<Outcome, ProcessError> {
    match &a.connect {
        None => plant::run(ctx),
        Some(ep) => {
            let tls = a.tls_ca.as_ref().map(|ca| zcfg::Tls {
                root_ca: Some(ca.clone()),
                certificate: a.tls_cert.clone(),
                private_key: a.tls_key.clone(),
                mutual: a.tls_cert.is_some(),
            });
            far::run(ctx, ep, tls)
        }
    }
}

/// Real time: SCHED_FIFO and the core, before Zenoh starts its threads (they inherit
/// both). By default the link shares the chain's core below the stages' priorities, so it
/// never preempts them (`pipeline.realtime` of the scenario; absent = unpinned).
fn realtime(ctx: &mut Ctx) {
    if ctx.mode() != scenario::Mode::Realtime {
        return;
    }
    let rt = &ctx.scenario.pipeline.realtime;
    let w = runtime::sched::apply(&runtime::sched::Settings::realtime(rt, Process::Link));
    for line in &w {
        runtime::complain!("warning: link-proc: {line}");
    }
    ctx.warnings.extend(w);
}

/// How long to wait for the other side before the run starts [s].
fn attach_wait(ctx: &Ctx) -> std::time::Duration {
    let p = &ctx.scenario.pipeline;
    std::time::Duration::from_secs_f64(p.attach_timeout_s)
}
