//! `hil ipc layout`: the wire contract, printed from the Rust types (docs/wire.md).

use crate::args::LayoutArgs;
use crate::error::CliError;
use ipc::layout::{FLAGS, TypeLayout, layouts};
use ipc::qos;
use std::fmt::Write as _;
use std::process::ExitCode;

/// `hil ipc layout [--json | --c-header]`.
pub fn layout(a: &LayoutArgs) -> Result<ExitCode, CliError> {
    let types = layouts();
    let text = if a.json {
        json(&types)
    } else if a.c_header {
        c_header(&types)
    } else {
        table(&types)
    };
    runtime::say_inline!("{text}");
    Ok(ExitCode::SUCCESS)
}

fn json(types: &[TypeLayout]) -> String {
    let v = serde_json::json!({
        "types": types,
        "flags": FLAGS.iter().map(|(n, v)| (n.to_string(), *v)).collect::<std::collections::BTreeMap<_, _>>(),
        "qos": {
            "subscriber_max_buffer_size": qos::MAX_BUFFER,
            "chain_buffer": qos::CHAIN_BUFFER,
            "max_unwoken": qos::MAX_UNWOKEN,
            "max_subscribers": qos::MAX_SUBSCRIBERS,
            "max_publishers": qos::MAX_PUBLISHERS,
            "max_nodes": qos::MAX_NODES,
            "subscriber_max_borrowed_samples": 2,
            "history_size": 0,
        },
    });
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}

fn table(types: &[TypeLayout]) -> String {
    let mut o = String::new();
    for t in types {
        let _ = writeln!(
            o,
            "{} ({}): {} bytes, align {}{}",
            t.rust_name,
            t.type_name,
            t.size,
            t.align,
            t.service
                .map(|s| format!(", service {s}"))
                .unwrap_or_default()
        );
        for f in &t.fields {
            let _ = writeln!(
                o,
                "  {:>5}  {:<24} {}{}",
                f.offset,
                f.name,
                f.element,
                if f.count > 1 {
                    format!("[{}]", f.count)
                } else {
                    String::new()
                }
            );
        }
    }
    o
}

/// The C declaration of a field.
fn c_field(element: &str, name: &str, count: usize) -> String {
    let ty = match element {
        "u8" => "uint8_t".to_string(),
        "u32" => "uint32_t".to_string(),
        "u64" => "uint64_t".to_string(),
        "f64" => "double".to_string(),
        // A sample embedded in another (StatLine in ProcessStats, the chain's four in
        // SimFrames): declared before it.
        other => format!("hil_{other}"),
    };
    let name = name.replace('.', "_");
    if count > 1 {
        format!("{ty} {name}[{count}];")
    } else {
        format!("{ty} {name};")
    }
}

fn c_header(types: &[TypeLayout]) -> String {
    let mut o = String::from(
        "/* hil_samples.h: the samples of a hil run, as `hil ipc layout --c-header` prints them from\n\
         * the Rust types. Generated: do not edit. The header fields are flattened\n\
         * (`header_run_id` ...). Type names for iceoryx2 (IOX2_TYPE_NAME) are in each comment. */\n\
         #ifndef HIL_SAMPLES_H\n#define HIL_SAMPLES_H\n\n#include <assert.h>\n#include <stddef.h>\n#include <stdint.h>\n\n",
    );
    for (n, v) in FLAGS {
        let _ = writeln!(o, "#define HIL_FLAG_{n} {v}u");
    }
    o.push('\n');
    // StatLine first: ProcessStats embeds it.
    let mut order: Vec<&TypeLayout> = types.iter().filter(|t| t.service.is_none()).collect();
    order.extend(types.iter().filter(|t| t.service.is_some()));
    for t in order {
        let name = format!("hil_{}", t.rust_name);
        let _ = writeln!(
            o,
            "/* {}: type name \"{}\"{} */\ntypedef struct {name} {{",
            t.rust_name,
            t.type_name,
            t.service
                .map(|s| format!(", service \"{s}\", event \"{s}/evt\""))
                .unwrap_or_default()
        );
        for f in &t.fields {
            let _ = writeln!(o, "    {}", c_field(f.element, f.name, f.count));
        }
        let _ = writeln!(o, "}} {name};");
        let _ = writeln!(
            o,
            "static_assert(sizeof({name}) == {}, \"{name} size\");\nstatic_assert(_Alignof({name}) == {}, \"{name} alignment\");",
            t.size, t.align
        );
        for f in &t.fields {
            let _ = writeln!(
                o,
                "static_assert(offsetof({name}, {}) == {}, \"{name}.{}\");",
                f.name.replace('.', "_"),
                f.offset,
                f.name
            );
        }
        o.push('\n');
    }
    o.push_str("#endif /* HIL_SAMPLES_H */\n");
    o
}
