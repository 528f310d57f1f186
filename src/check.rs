//! `deltafish check`: compare a run's series with the references its case declares.

use crate::case::{Case, CheckCfg, CheckKind};
use crate::run::Summary;
use std::path::Path;

/// One line of the check table.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub quantity: String,
    /// What was compared: "at t = 2 s", "peak time in [a, b] s", "curve FILE".
    pub what: String,
    pub value: Option<f64>,
    pub reference: Option<f64>,
    pub tolerance: String,
    pub pass: bool,
}

/// Read a reference curve: columns `t_star` and `x_star`, `#` comments allowed.
pub fn read_curve(path: &Path) -> Result<Vec<(f64, f64)>, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("cannot read reference curve {}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').map(|h| h.trim()).collect();
    let it = head
        .iter()
        .position(|h| *h == "t_star")
        .ok_or_else(|| format!("{}: no t_star column", path.display()))?;
    let ix = head
        .iter()
        .position(|h| *h == "x_star")
        .ok_or_else(|| format!("{}: no x_star column", path.display()))?;
    let mut pts = Vec::new();
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        let p = |k: usize| v.get(k).and_then(|s| s.trim().parse::<f64>().ok());
        if let (Some(t), Some(x)) = (p(it), p(ix)) {
            pts.push((t, x));
        }
    }
    Ok(pts)
}

/// Linear interpolation of column k at time t; None outside the series.
pub fn interpolate(rows: &[Vec<f64>], k: usize, t: f64) -> Option<f64> {
    let j = rows.iter().position(|r| r[0] >= t)?;
    if j == 0 {
        return (rows[0][0] - t).abs().le(&1e-12).then(|| rows[0][k]);
    }
    let (a, b) = (&rows[j - 1], &rows[j]);
    let f = (t - a[0]) / (b[0] - a[0]);
    Some(a[k] + f * (b[k] - a[k]))
}

fn tolerance(c: &CheckCfg) -> String {
    match (c.min, c.max) {
        (Some(a), Some(b)) => format!("[{a}, {b}]"),
        (Some(a), None) => format!(">= {a}"),
        (None, Some(b)) => format!("<= {b}"),
        _ => String::new(),
    }
}

/// Evaluate every check of the case on a run. `case_dir` resolves curve paths.
pub fn evaluate(case: &Case, case_dir: &Path, s: &Summary) -> Vec<Outcome> {
    case.check
        .iter()
        .map(|c| {
            let k = s.columns.iter().position(|col| col.name == c.quantity);
            let (what, value) = match (c.kind, k) {
                (_, None) => ("missing column".to_string(), None),
                (CheckKind::Value, Some(k)) => {
                    let at = c.at.unwrap_or(case.time.t_end);
                    (format!("at t = {at} s"), s.at(&s.columns[k].name, at))
                }
                (CheckKind::PeakTime | CheckKind::PeakValue, Some(k)) => {
                    let [a, b] = c.window.unwrap_or([0.0, f64::INFINITY]);
                    let best = s
                        .rows
                        .iter()
                        .filter(|r| r[0] >= a && r[0] <= b)
                        .max_by(|x, y| x[k].total_cmp(&y[k]));
                    let v = best.map(|r| if c.kind == CheckKind::PeakTime { r[0] } else { r[k] });
                    let w = if c.kind == CheckKind::PeakTime {
                        "time of peak"
                    } else {
                        "peak"
                    };
                    (format!("{w} in [{a}, {b}] s"), v)
                }
                (CheckKind::Curve, Some(k)) => {
                    let file = c.curve.clone().unwrap_or_default();
                    let path = [case_dir.join(&file), file.clone().into()]
                        .into_iter()
                        .find(|p| p.exists());
                    // Every curve point up to `until` must be covered by the run; a point the run
                    // did not reach (a blow-up, a short run) fails the check.
                    let v = path.and_then(|p| read_curve(&p).ok()).and_then(|pts| {
                        pts.iter()
                            .filter(|(t, x)| *t > 0.0 && *x > 0.0 && c.until.is_none_or(|u| *t <= u))
                            .map(|(t, x)| {
                                interpolate(&s.rows, k, t / c.t_scale).map(|v| ((v / c.y_scale) - x).abs() / x)
                            })
                            .try_fold(0.0f64, |m, e| e.map(|e| m.max(e)))
                    });
                    (
                        format!(
                            "max rel. error vs {}",
                            Path::new(&file)
                                .file_name()
                                .map(|f| f.to_string_lossy().to_string())
                                .unwrap_or(file.clone())
                        ),
                        v,
                    )
                }
            };
            let pass =
                value.is_some_and(|v| v.is_finite() && c.min.is_none_or(|m| v >= m) && c.max.is_none_or(|m| v <= m));
            Outcome {
                quantity: c.quantity.clone(),
                what,
                value,
                reference: c.reference,
                tolerance: tolerance(c),
                pass,
            }
        })
        .collect()
}
