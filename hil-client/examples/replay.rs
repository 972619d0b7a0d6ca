//! Replay the commands of an earlier run: on each controller frame, send the command that
//! run's controller computed (its `controller.csv`). Against the same scenario in lockstep
//! it reproduces that run's trajectory digest bit for bit.
//!
//! ```text
//! hil run --scenario case1 --out runA                       # the built-in law
//! hil run --scenario case1 --controller external --out runB &
//! cargo run --release -p hil-client --example replay -- runB runA/controller.csv
//! ```

use std::collections::HashMap;
use std::process::ExitCode;

fn load(path: &str) -> Result<HashMap<u64, [f64; 4]>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut rows = HashMap::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = |what: &str| format!("{path}:{}: {what}", n + 1);
        if f.len() != 6 {
            return Err(bad("expected t_s,frame and 4 commands"));
        }
        let frame = f[1].parse().map_err(|_| bad("frame is not an integer"))?;
        let mut u = [0.0; 4];
        for i in 0..4 {
            u[i] = f[2 + i]
                .parse()
                .map_err(|_| bad("a command is not a number"))?;
        }
        rows.insert(frame, u);
    }
    Ok(rows)
}

fn run(dir: &str, log: &str) -> Result<(), Box<dyn std::error::Error>> {
    let rows = load(log)?;
    let s = hil_client::attach(dir, "replay")?;
    for m in s.measurements() {
        let m = m?;
        if m.is_final {
            break;
        }
        let u = rows
            .get(&m.frame)
            .ok_or_else(|| format!("{log} has no command for frame {}", m.frame))?;
        s.send(m.frame, *u)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: replay RUN_DIR CONTROLLER_CSV");
        return ExitCode::from(2);
    }
    match run(&args[1], &args[2]) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("replay: {}", hil_client::error_chain(e.as_ref()));
            ExitCode::FAILURE
        }
    }
}
