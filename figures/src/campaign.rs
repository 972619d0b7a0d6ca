//! Maps of a campaign directory (`hil sweep`'s `campaign.toml` and `runs.csv`): a metric
//! and the pass rate over two axes, one map per value of a third axis, side by side.
//! Grid axes give one cell per value; random axes are binned.

use crate::PlotError;
use campaign::Campaign;
use plot::{ColorScale, Facet, Format, Heatmap, IndexPage, IndexTable};
use std::path::{Path, PathBuf};

/// Which columns to map; `None`: the defaults (see [`plot_campaign`]).
#[derive(Debug, Clone, Default)]
pub struct MapChoice {
    /// Column across.
    pub x: Option<String>,
    /// Column up.
    pub y: Option<String>,
    /// Column that splits the maps side by side.
    pub facet: Option<String>,
    /// Metric coloured in the value map.
    pub metric: Option<String>,
    /// Bins of a random axis.
    pub bins: usize,
}

/// Why a campaign cannot be mapped (bad input: exit 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct MapError(pub String);

/// An axis of the maps: its cells and which cell a row's value falls in.
struct Axis {
    column: usize,
    name: String,
    ticks: Vec<String>,
    /// Grid: the values as written; random: bin edges.
    kind: AxisKind,
}

enum AxisKind {
    Values(Vec<String>),
    Bins { lo: f64, hi: f64, n: usize },
}

impl Axis {
    fn cell(&self, v: &str) -> Option<usize> {
        match &self.kind {
            AxisKind::Values(vals) => vals.iter().position(|x| x == v),
            AxisKind::Bins { lo, hi, n } => {
                let x: f64 = v.parse().ok()?;
                let t = if hi > lo { (x - lo) / (hi - lo) } else { 0.0 };
                Some(((t * *n as f64) as usize).min(n - 1))
            }
        }
    }
}

fn fmt(v: f64) -> String {
    let a = v.abs();
    if a >= 100.0 || a == 0.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// Map the campaign in `dir` into `out`: `map.*` (the metric, mean per cell) and
/// `pass.*` (the pass rate per cell), and `index.html`. Defaults: the first two grid axes
/// (y, x) and the third as facets; without grid axes, the first two random axes binned.
pub fn plot_campaign(
    dir: &Path,
    out: &Path,
    formats: &[Format],
    choice: &MapChoice,
) -> Result<Vec<PathBuf>, PlotError> {
    let bad = |m: String| PlotError::Map(MapError(m));
    let spec_path = dir.join("campaign.toml");
    let c = Campaign::load(&spec_path).map_err(|e| bad(e.to_string()))?;
    let runs = dir.join("runs.csv");
    let mut reader = campaign::table::Reader::open(&runs).map_err(|e| bad(e.to_string()))?;
    let names = reader.names.clone();
    let mut rows = Vec::new();
    while let Some(r) = reader.next_row().map_err(|e| bad(e.to_string()))? {
        rows.push(r.cells);
    }
    if rows.is_empty() {
        return Err(bad(format!("{}: no runs to map", runs.display())));
    }
    let col = |n: &str| -> Result<usize, PlotError> {
        names.iter().position(|c| c == n).ok_or_else(|| {
            bad(format!(
                "{}: no column `{n}`; the axes are {} and the metrics {}",
                runs.display(),
                c.columns().join(", "),
                c.spec.metrics.join(", ")
            ))
        })
    };
    let grid: Vec<String> = c.spec.grid.iter().map(|g| g.target.column()).collect();
    let random: Vec<String> = c.spec.random.iter().map(|r| r.target.column()).collect();
    let axes: Vec<&String> = grid.iter().chain(&random).collect();
    let (mut y, mut x, mut facet) = match (grid.len(), random.len()) {
        (g, _) if g >= 2 => (
            Some(grid[0].clone()),
            Some(grid[1].clone()),
            grid.get(2).cloned(),
        ),
        (1, r) if r >= 1 => (Some(grid[0].clone()), Some(random[0].clone()), None),
        (1, _) => (None, Some(grid[0].clone()), None),
        (_, r) if r >= 2 => (Some(random[1].clone()), Some(random[0].clone()), None),
        _ => (None, axes.first().map(|a| a.to_string()), None),
    };
    if choice.x.is_some() {
        x = choice.x.clone();
    }
    if choice.y.is_some() {
        y = choice.y.clone();
    }
    if choice.facet.is_some() {
        facet = choice.facet.clone();
    }
    let make_axis = |name: &str| -> Result<Axis, PlotError> {
        let column = col(name)?;
        if let Some(g) = c.spec.grid.iter().find(|g| g.target.column() == name) {
            let vals: Vec<String> = g.values.iter().map(campaign::table::cell).collect();
            return Ok(Axis {
                column,
                name: name.to_string(),
                ticks: vals.clone(),
                kind: AxisKind::Values(vals),
            });
        }
        let xs: Vec<f64> = rows.iter().filter_map(|r| r[column].parse().ok()).collect();
        if xs.len() < rows.len() {
            // Strings (a choice axis): one cell per value seen.
            let mut vals: Vec<String> = rows.iter().map(|r| r[column].clone()).collect();
            vals.sort();
            vals.dedup();
            return Ok(Axis {
                column,
                name: name.to_string(),
                ticks: vals.clone(),
                kind: AxisKind::Values(vals),
            });
        }
        let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let n = choice.bins.max(1);
        let ticks = (0..n)
            .map(|k| fmt(lo + (hi - lo) * (k as f64 + 0.5) / n as f64))
            .collect();
        Ok(Axis {
            column,
            name: name.to_string(),
            ticks,
            kind: AxisKind::Bins { lo, hi, n },
        })
    };
    let x_axis = make_axis(x.as_deref().unwrap_or_default())?;
    let y_axis = match &y {
        Some(n) => make_axis(n)?,
        None => Axis {
            column: usize::MAX,
            name: String::new(),
            ticks: vec![String::new()],
            kind: AxisKind::Values(vec![String::new()]),
        },
    };
    let facet_axis = facet.as_deref().map(make_axis).transpose()?;
    let metric = choice
        .metric
        .clone()
        .unwrap_or_else(|| c.spec.worst_metric());
    let m_col = col(&metric)?;
    let pass_col = col("pass")?;
    let facets: Vec<(String, Option<usize>)> = match &facet_axis {
        Some(f) => f
            .ticks
            .iter()
            .enumerate()
            .map(|(k, t)| (format!("{} = {t}", f.name), Some(k)))
            .collect(),
        None => vec![(String::new(), None)],
    };
    let (nx, ny) = (x_axis.ticks.len(), y_axis.ticks.len());
    let mut value_facets = Vec::new();
    let mut pass_facets = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (title, fk) in &facets {
        let mut sum = vec![vec![(0.0, 0usize, 0usize, 0usize); nx]; ny];
        for r in &rows {
            if let (Some(f), Some(k)) = (&facet_axis, fk)
                && f.cell(&r[f.column]) != Some(*k)
            {
                continue;
            }
            let Some(cx) = x_axis.cell(&r[x_axis.column]) else {
                continue;
            };
            let cy = if y_axis.column == usize::MAX {
                Some(0)
            } else {
                y_axis.cell(&r[y_axis.column])
            };
            let Some(cy) = cy else { continue };
            let cell = &mut sum[cy][cx];
            if let Ok(v) = r[m_col].parse::<f64>() {
                cell.0 += v;
                cell.1 += 1;
            }
            cell.2 += usize::from(r[pass_col] == "true");
            cell.3 += 1;
        }
        let values: Vec<Vec<Option<f64>>> = sum
            .iter()
            .map(|row| {
                row.iter()
                    .map(|c| (c.1 > 0).then(|| c.0 / c.1 as f64))
                    .collect()
            })
            .collect();
        for v in values.iter().flatten().flatten() {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        let passes = sum
            .iter()
            .map(|row| {
                row.iter()
                    .map(|c| (c.3 > 0).then(|| c.2 as f64 / c.3 as f64))
                    .collect()
            })
            .collect();
        value_facets.push(Facet {
            title: title.clone(),
            cells: values,
        });
        pass_facets.push(Facet {
            title: title.clone(),
            cells: passes,
        });
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let log = lo > 0.0 && hi / lo > 20.0;
    let per_cell = if rows.len() > nx * ny * facets.len() {
        "mean per cell, "
    } else {
        ""
    };
    let x_label = match x_axis.kind {
        AxisKind::Bins { n, .. } => format!("{} ({n} bins)", x_axis.name),
        _ => x_axis.name.clone(),
    };
    let y_label = match y_axis.kind {
        AxisKind::Bins { n, .. } => format!("{} ({n} bins)", y_axis.name),
        _ => y_axis.name.clone(),
    };
    let map = Heatmap {
        title: format!("{}: {metric} ({per_cell}{} runs)", c.spec.name, rows.len()),
        x_label: x_label.clone(),
        y_label: y_label.clone(),
        x_ticks: x_axis.ticks.clone(),
        y_ticks: y_axis.ticks.clone(),
        facets: value_facets,
        scale: ColorScale::Sequential { lo, hi, log },
        value_label: metric.clone(),
    };
    let pass = Heatmap {
        title: format!("{}: pass rate of `{}`", c.spec.name, c.spec.pass),
        scale: ColorScale::PassFraction,
        value_label: "pass rate".into(),
        facets: pass_facets,
        ..map.clone()
    };
    crate::create_out(out)?;
    let mut files = Vec::new();
    let mut page_figs = Vec::new();
    for (name, h) in [("map", &map), ("pass", &pass)] {
        if let Some(f) = crate::write_figure(h, name, &h.title, out, formats, &mut files)? {
            page_figs.push(f);
        }
    }
    let summary: Option<campaign::CampaignSummary> =
        std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
    let mut tables = Vec::new();
    if let Some(s) = &summary {
        tables.push(IndexTable {
            title: "Campaign".into(),
            header: vec![
                "rows".into(),
                "planned".into(),
                "passed".into(),
                "pass rate".into(),
                "rule".into(),
            ],
            rows: vec![vec![
                s.rows.to_string(),
                s.planned.to_string(),
                s.passed.to_string(),
                format!("{:.1} %", 100.0 * s.pass_rate),
                s.pass_rule.clone(),
            ]],
        });
        let mut header = vec!["index".to_string(), s.worst_by.clone(), "status".into()];
        header.extend(c.columns());
        tables.push(IndexTable {
            title: format!(
                "Worst runs by {} (replay: hil sweep {} --only INDEX)",
                s.worst_by,
                spec_path.display()
            ),
            header,
            rows: s
                .worst
                .iter()
                .map(|w| {
                    let mut r = vec![
                        w.index.to_string(),
                        w.value.map_or("-".into(), fmt),
                        w.status.clone(),
                    ];
                    r.extend(w.params.iter().map(|(_, v)| v.clone()));
                    r
                })
                .collect(),
        });
    }
    let page = IndexPage {
        title: format!("hil campaign report: {}", c.spec.name),
        lines: vec![
            c.spec.description.clone(),
            format!("{} runs from {}", rows.len(), runs.display()),
        ],
        tables,
        figures: page_figs,
    };
    let index = out.join("index.html");
    std::fs::write(&index, plot::index_html(&page)).map_err(|source| PlotError::Write {
        path: index.clone(),
        source,
    })?;
    files.push(index);
    Ok(files)
}
