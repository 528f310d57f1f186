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
    /// Whether `pass` counts (`CheckCfg::gate`); otherwise the value is reported only.
    pub gated: bool,
}

/// Read a reference curve: the columns `t_col` and `y_col` of a CSV file, `#` comments
/// allowed; sorted by time, the values of a repeated time averaged (digitised curves repeat).
pub fn read_curve(path: &Path, t_col: &str, y_col: &str) -> Result<Vec<(f64, f64)>, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("cannot read reference curve {}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').map(|h| h.trim()).collect();
    let column = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column `{name}` (it has {})", path.display(), head.join(", ")))
    };
    let (it, iy) = (column(t_col)?, column(y_col)?);
    let mut pts = Vec::new();
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        let p = |k: usize| v.get(k).and_then(|s| s.trim().parse::<f64>().ok());
        if let (Some(t), Some(x)) = (p(it), p(iy)) {
            pts.push((t, x));
        }
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64, usize)> = Vec::with_capacity(pts.len());
    for (t, x) in pts {
        match out.last_mut() {
            Some(last) if last.0 == t => {
                last.1 += x;
                last.2 += 1;
            }
            _ => out.push((t, x, 1)),
        }
    }
    Ok(out.into_iter().map(|(t, x, n)| (t, x / n as f64)).collect())
}

/// The largest reference curve file read (bytes): a check's curve is a digitised figure.
pub const MAX_CURVE_BYTES: u64 = 16 << 20;

/// Validate a case's checks before anything runs: each quantity must be a column of the case's
/// series, and each curve file (resolved against `case_dir`, then the working directory) must
/// exist, be at most `MAX_CURVE_BYTES` and hold the named columns with at least two points.
pub fn validate(case: &Case, case_dir: &Path) -> Result<(), crate::case::CaseError> {
    let columns = crate::diagnostics::columns_of(case);
    for (c, chk) in case.check.iter().enumerate() {
        if !columns.iter().any(|col| col.name == chk.quantity) {
            let names: Vec<&str> = columns.iter().map(|c| c.name.as_str()).collect();
            return Err(crate::case::err(
                &format!("check[{c}].quantity"),
                format!("{:?}", chk.quantity),
                &format!("must be a column of the series: {}", names.join(", ")),
            ));
        }
        let Some(file) = &chk.curve else { continue };
        if !matches!(chk.kind, CheckKind::Curve | CheckKind::MeanAbsDifference) {
            continue;
        }
        let field = format!("check[{c}].curve");
        let path = [case_dir.join(file), file.into()].into_iter().find(|p| p.is_file());
        let Some(path) = path else {
            return Err(crate::case::err(
                &field,
                file,
                &format!("no such file (beside the case in {} or here)", case_dir.display()),
            ));
        };
        let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(u64::MAX);
        if len > MAX_CURVE_BYTES {
            return Err(crate::case::err(
                &field,
                file,
                &format!("is {len} bytes, more than {MAX_CURVE_BYTES}"),
            ));
        }
        match read_curve(&path, &chk.curve_t, &chk.curve_y) {
            Ok(pts) if pts.len() >= 2 => {}
            Ok(pts) => {
                return Err(crate::case::err(
                    &field,
                    file,
                    &format!("has {} points; a curve needs at least 2", pts.len()),
                ))
            }
            Err(e) => return Err(crate::case::err(&field, file, &e)),
        }
    }
    Ok(())
}

/// Linear interpolation of a sorted curve at t; None outside its span.
pub fn curve_at(curve: &[(f64, f64)], t: f64) -> Option<f64> {
    let j = curve.iter().position(|p| p.0 >= t)?;
    if j == 0 {
        return (curve[0].0 == t).then_some(curve[0].1);
    }
    let (a, b) = (curve[j - 1], curve[j]);
    Some(a.1 + (t - a.0) / (b.0 - a.0) * (b.1 - a.1))
}

/// The mean of |y/y_scale − curve(t · t_scale)| over the rows whose scaled time lies in
/// `window`, the curve scaled by `curve_t_scale` and `curve_y_scale`; None if a row falls
/// outside the curve or none lies in the window.
pub fn mean_abs_difference(rows: &[Vec<f64>], k: usize, c: &CheckCfg, curve: &[(f64, f64)]) -> Option<f64> {
    let curve: Vec<(f64, f64)> = curve
        .iter()
        .map(|&(t, y)| (t * c.curve_t_scale, y * c.curve_y_scale))
        .collect();
    let [a, b] = c.window.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
    let (mut sum, mut n) = (0.0, 0usize);
    for r in rows {
        let t = r[0] * c.t_scale;
        if t < a || t > b {
            continue;
        }
        sum += (r[k] / c.y_scale - curve_at(&curve, t)?).abs();
        n += 1;
    }
    (n > 0).then(|| sum / n as f64)
}

/// The time mean of column k over the rows with t in [a, b], each weighted by half the
/// interval to each neighbour inside the window; None with fewer than two rows there.
pub fn window_mean(rows: &[Vec<f64>], k: usize, [a, b]: [f64; 2]) -> Option<f64> {
    let sel: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] >= a && r[0] <= b).collect();
    if sel.len() < 2 {
        return None;
    }
    let (mut sum, mut span) = (0.0, 0.0);
    for w in sel.windows(2) {
        let dt = w[1][0] - w[0][0];
        sum += 0.5 * dt * (w[0][k] + w[1][k]);
        span += dt;
    }
    (span > 0.0).then(|| sum / span)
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

/// A check's reference curve: its file's name, and its points if the file (relative to the case
/// file's folder or the working directory) reads.
fn reference_curve(case_dir: &Path, c: &CheckCfg) -> (String, Option<Vec<(f64, f64)>>) {
    let file = c.curve.clone().unwrap_or_default();
    let name = Path::new(&file)
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or(file.clone());
    let curve = [case_dir.join(&file), file.into()]
        .into_iter()
        .find(|p| p.exists())
        .and_then(|p| read_curve(&p, &c.curve_t, &c.curve_y).ok());
    (name, curve)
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
                    let (name, curve) = reference_curve(case_dir, c);
                    // Every curve point up to `until` must be covered by the run; a point the run
                    // did not reach (a blow-up, a short run) fails the check.
                    let v = curve.and_then(|pts| {
                        pts.iter()
                            .map(|&(t, x)| (t * c.curve_t_scale, x * c.curve_y_scale))
                            .filter(|(t, x)| *t > 0.0 && *x > 0.0 && c.until.is_none_or(|u| *t <= u))
                            .map(|(t, x)| {
                                interpolate(&s.rows, k, t / c.t_scale).map(|v| ((v / c.y_scale) - x).abs() / x)
                            })
                            .try_fold(0.0f64, |m, e| e.map(|e| m.max(e)))
                    });
                    (format!("max rel. error vs {name}"), v)
                }
                (CheckKind::WindowMean, Some(k)) => {
                    let w = c.window.unwrap_or([0.0, f64::INFINITY]);
                    (format!("mean over [{}, {}] s", w[0], w[1]), window_mean(&s.rows, k, w))
                }
                (CheckKind::MeanAbsDifference, Some(k)) => {
                    let (name, curve) = reference_curve(case_dir, c);
                    let v = curve.and_then(|curve| mean_abs_difference(&s.rows, k, c, &curve));
                    (format!("mean |diff| vs {name} {}", c.curve_y), v)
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
                gated: c.gate,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(toml: &str) -> CheckCfg {
        toml::from_str(toml).unwrap()
    }

    #[test]
    fn a_window_mean_weights_each_row_by_the_time_it_stands_for() {
        // y = t on unevenly spaced rows: the time mean over [1, 3] is 2 whatever the spacing
        // (the trapezoid rule is exact for a linear function); a plain mean of the rows there is 1.52.
        let rows: Vec<Vec<f64>> = [0.5, 1.0, 1.1, 1.2, 1.3, 3.0, 4.0]
            .iter()
            .map(|&t| vec![t, t])
            .collect();
        assert!((window_mean(&rows, 1, [1.0, 3.0]).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(window_mean(&rows, 1, [3.5, 3.9]), None);
    }

    #[test]
    fn a_curve_is_read_sorted_with_repeated_times_averaged() {
        let path = std::env::temp_dir().join(format!("deltafish-curve-{}.csv", std::process::id()));
        std::fs::write(&path, "# a digitised curve\ntime,P\n2,4\n1,1\n2,6\n3,9\n").unwrap();
        let c = read_curve(&path, "time", "P").unwrap();
        assert_eq!(c, vec![(1.0, 1.0), (2.0, 5.0), (3.0, 9.0)]);
        assert!(read_curve(&path, "t", "P").unwrap_err().contains("no column `t`"));
        assert_eq!(curve_at(&c, 1.5), Some(3.0));
        assert_eq!(curve_at(&c, 0.5), None);
        assert_eq!(curve_at(&c, 3.5), None);
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn the_mean_absolute_difference_compares_scaled_rows_inside_the_window() {
        // Rows t = 0 … 10 s of y = 2t against the curve (t, t + 1) given in ms and halves: with
        // y_scale 2 and the curve scaled back (t × 1e-3, y × 2) the difference is 1 at every row.
        let rows: Vec<Vec<f64>> = (0..=10).map(|k| vec![k as f64, 2.0 * k as f64]).collect();
        let curve: Vec<(f64, f64)> = (0..=10).map(|k| (1000.0 * k as f64, 0.5 * (k as f64 + 1.0))).collect();
        let c = check(
            "quantity = \"y\"\nkind = \"mean_abs_difference\"\ny_scale = 2.0\ncurve_t_scale = 1e-3\ncurve_y_scale = 2.0\nwindow = [2.0, 8.0]\nmax = 1.0",
        );
        let m = mean_abs_difference(&rows, 1, &c, &curve).unwrap();
        assert!((m - 1.0).abs() < 1e-12, "{m}");
        // A window past the curve's end: a row the curve does not cover fails the comparison.
        let late = CheckCfg {
            window: Some([8.0, 12.0]),
            ..c.clone()
        };
        let short: Vec<(f64, f64)> = curve[..9].to_vec();
        assert_eq!(mean_abs_difference(&rows, 1, &late, &short), None);
        let empty = CheckCfg {
            window: Some([20.0, 30.0]),
            ..c
        };
        assert_eq!(mean_abs_difference(&rows, 1, &empty, &curve), None);
    }
}
