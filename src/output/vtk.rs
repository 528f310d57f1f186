//! ParaView output: one VTK XML PolyData file (`.vtp`) per output frame with every particle
//! field, and a `.pvd` collection carrying the simulated times; binary data inline as base64
//! (VTK's `format="binary"`: a UInt32 byte count, then the little-endian values, encoded as one
//! block), so ParaView, VTK and meshio read it without an appended section.
//!
//! `OUT/vtk/particles.pvd` indexes `particles_NNNNNN.vtp` (fluid, then wall ghosts; `kind` 0 fluid,
//! 1 wall); each body has `body_<name>.pvd` and `body_<name>_NNNNNN.vtp`. The collections are
//! rewritten after every frame, so an interrupted run leaves a readable index.

use crate::particles::Kind;
use crate::scheme::Solver;
use base64::Engine;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes the `.vtp` series and their `.pvd` indexes of a run.
pub struct VtkWriter {
    dir: PathBuf,
    /// (collection name, [(t, file)]).
    series: Vec<(String, Vec<(f64, String)>)>,
    frame: usize,
}

fn b64<T: Copy>(values: &[T], to_le: impl Fn(T, &mut Vec<u8>)) -> String {
    let mut bytes = Vec::with_capacity(4 + std::mem::size_of_val(values));
    bytes.extend_from_slice(&0u32.to_le_bytes());
    for &v in values {
        to_le(v, &mut bytes);
    }
    let n = (bytes.len() - 4) as u32;
    bytes[..4].copy_from_slice(&n.to_le_bytes());
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn f64s(v: &[f64]) -> String {
    b64(v, |x, b| b.extend_from_slice(&x.to_le_bytes()))
}

fn i32s(v: &[i32]) -> String {
    b64(v, |x, b| b.extend_from_slice(&x.to_le_bytes()))
}

fn array(out: &mut String, ty: &str, name: &str, comps: usize, data: String) {
    let _ = writeln!(
        out,
        r#"        <DataArray type="{ty}" Name="{name}" NumberOfComponents="{comps}" format="binary">{data}</DataArray>"#
    );
}

/// One PolyData file of points with vertex cells and the given point fields.
fn polydata(points: &[[f64; 2]], fields: &[(&str, Field)]) -> String {
    let n = points.len();
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\">\n  <PolyData>\n");
    let _ = writeln!(
        s,
        r#"    <Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">"#
    );
    s.push_str("      <PointData>\n");
    for (name, f) in fields {
        match f {
            Field::Scalar(v) => array(&mut s, "Float64", name, 1, f64s(v)),
            Field::Vector(v) => {
                let flat: Vec<f64> = v.iter().flat_map(|a| [a[0], a[1], 0.0]).collect();
                array(&mut s, "Float64", name, 3, f64s(&flat))
            }
            Field::Int(v) => array(&mut s, "Int32", name, 1, i32s(v)),
        }
    }
    s.push_str("      </PointData>\n      <Points>\n");
    let flat: Vec<f64> = points.iter().flat_map(|a| [a[0], a[1], 0.0]).collect();
    array(&mut s, "Float64", "position", 3, f64s(&flat));
    s.push_str("      </Points>\n      <Verts>\n");
    let conn: Vec<i32> = (0..n as i32).collect();
    let offs: Vec<i32> = (1..=n as i32).collect();
    array(&mut s, "Int32", "connectivity", 1, i32s(&conn));
    array(&mut s, "Int32", "offsets", 1, i32s(&offs));
    s.push_str("      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}

/// A point field.
pub enum Field {
    Scalar(Vec<f64>),
    Vector(Vec<[f64; 2]>),
    Int(Vec<i32>),
}

fn pvd(entries: &[(f64, String)]) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for (t, f) in entries {
        let _ = writeln!(s, r#"    <DataSet timestep="{t:e}" group="" part="0" file="{f}"/>"#);
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

impl VtkWriter {
    /// Create `dir/vtk/`. A resumed run passes the times of the frames written before its
    /// checkpoint and the collections' names, so its .pvd files list them too and its frames
    /// are numbered after them.
    pub fn create(dir: &Path, prior_times: &[f64], names: &[String]) -> std::io::Result<Self> {
        let dir = dir.join("vtk");
        std::fs::create_dir_all(&dir)?;
        let series = names
            .iter()
            .map(|n| {
                (
                    n.clone(),
                    prior_times
                        .iter()
                        .enumerate()
                        .map(|(k, &t)| (t, format!("{n}_{k:06}.vtp")))
                        .collect(),
                )
            })
            .collect();
        Ok(VtkWriter {
            dir,
            series,
            frame: prior_times.len(),
        })
    }

    /// The collection names of a case: `particles` and `body_<name>` for each body.
    pub fn names(case: &crate::case::Case) -> Vec<String> {
        std::iter::once("particles".to_string())
            .chain(case.bodies.iter().map(|b| format!("body_{}", b.name)))
            .collect()
    }

    fn add(&mut self, series: &str, t: f64, body: String) -> std::io::Result<()> {
        let file = format!("{series}_{:06}.vtp", self.frame);
        std::fs::write(self.dir.join(&file), body)?;
        let k = match self.series.iter().position(|(n, _)| n == series) {
            Some(k) => k,
            None => {
                self.series.push((series.to_string(), Vec::new()));
                self.series.len() - 1
            }
        };
        self.series[k].1.push((t, file));
        std::fs::write(self.dir.join(format!("{series}.pvd")), pvd(&self.series[k].1))
    }

    /// Write one frame of the solver (after `Solver::surface`, so λ and classes are current).
    pub fn frame(&mut self, s: &Solver) -> std::io::Result<()> {
        let nf = s.parts.n_fluid;
        let w = s.vorticity();
        // Fluid in particle-id order, then the wall ghosts in index order.
        let mut order: Vec<usize> = vec![0; nf];
        for i in 0..nf {
            order[s.parts.id[i] as usize] = i;
        }
        order.extend((nf..s.parts.len()).filter(|&i| s.parts.kind[i] == Kind::Wall));
        let p = &s.parts;
        let pts: Vec<[f64; 2]> = order.iter().map(|&i| [p.x[i].x, p.x[i].y]).collect();
        let mut fields = vec![
            (
                "velocity",
                Field::Vector(order.iter().map(|&i| [p.u[i].x, p.u[i].y]).collect()),
            ),
            ("pressure", Field::Scalar(order.iter().map(|&i| p.p[i]).collect())),
            ("density", Field::Scalar(order.iter().map(|&i| p.rho[i]).collect())),
            ("mass", Field::Scalar(order.iter().map(|&i| p.m[i]).collect())),
            (
                "vorticity",
                Field::Scalar(order.iter().map(|&i| if i < nf { w[i] } else { 0.0 }).collect()),
            ),
            ("lambda", Field::Scalar(order.iter().map(|&i| p.lambda[i]).collect())),
            ("class", Field::Int(order.iter().map(|&i| p.class[i] as i32).collect())),
            ("kind", Field::Int(order.iter().map(|&i| p.kind[i] as i32).collect())),
            ("id", Field::Int(order.iter().map(|&i| p.id[i] as i32).collect())),
        ];
        if let Some(v) = &s.shown {
            // A refined run: each particle's level (0 the case's Δx, k at Δx/2^k; walls 0).
            let level = order
                .iter()
                .map(|&i| if i < nf { v.level[i] as i32 } else { 0 })
                .collect();
            fields.push(("level", Field::Int(level)));
        }
        self.add("particles", s.t, polydata(&pts, &fields))?;
        for b in &s.bodies {
            let r: Vec<usize> = b.range().collect();
            let pts: Vec<[f64; 2]> = r.iter().map(|&i| [p.x[i].x, p.x[i].y]).collect();
            let fields = vec![
                (
                    "velocity",
                    Field::Vector(r.iter().map(|&i| [p.u[i].x, p.u[i].y]).collect()),
                ),
                (
                    "acceleration",
                    Field::Vector(r.iter().map(|&i| [p.a_ghost[i].x, p.a_ghost[i].y]).collect()),
                ),
                ("pressure", Field::Scalar(r.iter().map(|&i| p.p[i]).collect())),
                ("density", Field::Scalar(r.iter().map(|&i| p.rho[i]).collect())),
                ("material_s", Field::Scalar(b.mat.iter().map(|m| m.x).collect())),
                ("material_n", Field::Scalar(b.mat.iter().map(|m| m.y).collect())),
                ("side", Field::Int(b.side.iter().map(|&v| v as i32).collect())),
                ("kind", Field::Int(r.iter().map(|&i| p.kind[i] as i32).collect())),
            ];
            self.add(&format!("body_{}", b.name), s.t, polydata(&pts, &fields))?;
        }
        self.frame += 1;
        Ok(())
    }
}

/// ParaView output as a sink: `OUT/vtk/` at every new output frame (`output.vtk`).
pub struct VtkSink {
    dir: PathBuf,
    writer: Option<VtkWriter>,
}

impl VtkSink {
    pub fn new(dir: &Path) -> Self {
        VtkSink {
            dir: dir.to_path_buf(),
            writer: None,
        }
    }
}

impl super::Sink for VtkSink {
    fn start(&mut self, run: &super::Start<'_>) -> std::io::Result<()> {
        let prior: Vec<f64> = run.loop_state.rows.iter().map(|r| r[0]).collect();
        self.writer = Some(VtkWriter::create(&self.dir, &prior, &VtkWriter::names(run.case))?);
        Ok(())
    }

    fn sample(&mut self, sample: &super::Sample<'_>) -> std::io::Result<()> {
        match self.writer.as_mut() {
            Some(w) if sample.new => w.frame(sample.solver),
            _ => Ok(()),
        }
    }
}
