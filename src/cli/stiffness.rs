//! `gearsynth stiffness`: angle-dependent mesh stiffness of the sun–planet and ring–planet
//! meshes, healthy or with a root crack (Chen & Shao 2013 Figs. 4–7).
//!
//! Output: a summary (text or `--json`), optionally the curve as CSV (`--csv`) and a PNG plot
//! (`--plot`). Everything is computed and validated before any file is written; files are
//! written under a temporary name in the target directory and renamed into place, so bad input
//! (exit 2) or a failure leaves no output file. Outputs follow [`crate::outfile`]: never the
//! config, an existing file only with `--force`, write failures one line on the flag.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use plotters::prelude::*;
use serde_json::json;

use crate::config::{ConfigFile, CrackSite, Fault};
use crate::error::{Error, Result};
use crate::outfile::write_atomic;
use crate::stiffness::{
    contact_ratio, fault_tables, stiffness_warnings, FaultTables, MeshKind, MeshTable,
};

/// Arguments of `gearsynth stiffness`.
#[derive(Debug, clap::Args)]
pub struct StiffnessArgs {
    /// Config file (TOML), e.g. datasets/chen2013.toml.
    #[arg(long)]
    pub config: PathBuf,
    /// Fault spec: healthy, sun:Q0,WC,Q2,ANGLE, planetK:Q0,WC,Q2,ANGLE (mm, ratio, mm, deg),
    /// or a named case of the config such as sun:crack2.Ds or planet1:crack2.Dp.
    #[arg(long, default_value = "healthy")]
    pub fault: String,
    /// Print the summary as JSON: {"sun_planet": {"mean","min","max","contact_ratio"},
    /// "ring_planet": {...}, "fault", "faulted_mesh", "healthy": {...}, "warnings"} (N/m).
    #[arg(long)]
    pub json: bool,
    /// Write the curve as CSV: sun angle relative to the carrier (deg), h (mesh cycles),
    /// healthy and faulted stiffness (N/m) of the faulted mesh (sun–planet when healthy).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write a PNG plot of stiffness vs sun angle (healthy and faulted overlaid).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Samples per mesh cycle in the CSV and plot.
    #[arg(long, default_value_t = 100)]
    pub samples_per_cycle: u32,
    /// Replace existing output files (never the config itself).
    #[arg(long)]
    pub force: bool,
}

/// What the command computed, before any output (also the Python package's `stiffness`).
pub struct StiffnessReport {
    fault: Option<Fault>,
    spec: String,
    healthy: FaultTables,
    faulted: FaultTables,
    /// Planet whose meshes are shown (0-based).
    planet: usize,
    faulted_meshes: Vec<String>,
    z_sun: u32,
    eps_sp: f64,
    eps_rp: f64,
    warnings: Vec<String>,
}

fn summary(t: &MeshTable, eps: f64) -> serde_json::Value {
    json!({
        "mean": t.mean(),
        "min": t.min(),
        "max": t.max(),
        "contact_ratio": eps,
        "period_cycles": t.period_cycles(),
    })
}

/// Check `--samples-per-cycle` (1..=10000).
pub fn check_samples_per_cycle(n: u32) -> Result<()> {
    if n == 0 || n > 10_000 {
        return Err(Error::input(
            "--samples-per-cycle",
            format!("must be in [1, 10000], got {n}"),
        ));
    }
    Ok(())
}

fn compute(args: &StiffnessArgs) -> Result<StiffnessReport> {
    check_samples_per_cycle(args.samples_per_cycle)?;
    if let Some(p) = &args.plot {
        let ok = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if !ok {
            return Err(Error::input(
                "--plot",
                format!("must name a .png file, got {}", p.display()),
            ));
        }
    }
    let cfg = ConfigFile::load(&args.config)?;
    let source = args.config.display().to_string();
    compute_from(&cfg, &source, &args.fault)
}

/// The report of a loaded config (read from `source`) for the fault spec `spec`.
pub fn compute_from(cfg: &ConfigFile, source: &str, spec: &str) -> Result<StiffnessReport> {
    let gb = cfg.gearbox().map_err(|e| e.in_file(source))?;
    crate::geometry::check_assembly(&gb).map_err(|e| e.in_file(source))?;
    let fault = cfg.fault(spec)?;
    let healthy = fault_tables(&gb, None).map_err(|e| e.in_file(source))?;
    let faulted = fault_tables(&gb, fault.as_ref())?;
    let mut faulted_meshes = Vec::new();
    let mut planet = 0;
    if let Some(f) = &fault {
        if !f.crack.is_null() {
            match f.site {
                CrackSite::Sun { .. } => {
                    faulted_meshes = (1..=gb.planets).map(|n| format!("sun-planet{n}")).collect();
                }
                CrackSite::Planet { planet: k, .. } => {
                    planet = k;
                    faulted_meshes.push(format!("sun-planet{}", k + 1));
                    if gb.planet_crack_on_ring_mesh {
                        faulted_meshes.push(format!("ring-planet{}", k + 1));
                    }
                }
            }
        }
    }
    Ok(StiffnessReport {
        spec: spec.to_string(),
        fault,
        healthy,
        faulted,
        planet,
        faulted_meshes,
        z_sun: gb.sun.teeth,
        eps_sp: contact_ratio(&gb, MeshKind::SunPlanet),
        eps_rp: contact_ratio(&gb, MeshKind::RingPlanet),
        warnings: stiffness_warnings(&gb)?,
    })
}

/// Stiffness curves over [`StiffnessReport::cycles`] mesh cycles (the CSV's columns, and both
/// meshes of the planet shown).
#[derive(Debug, Clone, Default)]
pub struct StiffnessCurves {
    /// Sun angle relative to the carrier (deg).
    pub sun_angle_deg: Vec<f64>,
    /// Mesh cycles h.
    pub h: Vec<f64>,
    /// Healthy sun–planet stiffness (N/m).
    pub sun_planet_healthy: Vec<f64>,
    /// Faulted sun–planet stiffness (N/m).
    pub sun_planet_faulted: Vec<f64>,
    /// Healthy ring–planet stiffness (N/m).
    pub ring_planet_healthy: Vec<f64>,
    /// Faulted ring–planet stiffness (N/m).
    pub ring_planet_faulted: Vec<f64>,
}

impl StiffnessReport {
    /// The curves at `per_cycle` samples per mesh cycle.
    pub fn curves(&self, per_cycle: u32) -> StiffnessCurves {
        let (hs, fs) = self.sp();
        let (hr, fr) = self.rp();
        let n = self.cycles() * per_cycle;
        let mut c = StiffnessCurves::default();
        for i in 0..n {
            let x = i as f64 / per_cycle as f64;
            c.sun_angle_deg.push(360.0 * x / self.z_sun as f64);
            c.h.push(x);
            c.sun_planet_healthy.push(hs.eval(x));
            c.sun_planet_faulted.push(fs.eval(x));
            c.ring_planet_healthy.push(hr.eval(x));
            c.ring_planet_faulted.push(fr.eval(x));
        }
        c
    }

    fn sp(&self) -> (&Arc<MeshTable>, &Arc<MeshTable>) {
        (
            &self.healthy.sun_planet[self.planet],
            &self.faulted.sun_planet[self.planet],
        )
    }

    fn rp(&self) -> (&Arc<MeshTable>, &Arc<MeshTable>) {
        (
            &self.healthy.ring_planet[self.planet],
            &self.faulted.ring_planet[self.planet],
        )
    }

    /// Number of mesh cycles shown: one revolution of the cracked gear (its tooth count), or
    /// one sun revolution relative to the carrier (Z_s cycles) when healthy.
    pub fn cycles(&self) -> u32 {
        let p = self.sp().1.period_cycles().max(self.rp().1.period_cycles());
        if p > 1 {
            p
        } else {
            self.z_sun
        }
    }

    /// The `--json` summary.
    pub fn json(&self) -> serde_json::Value {
        let (hs, fs) = self.sp();
        let (hr, fr) = self.rp();
        json!({
            "sun_planet": summary(fs, self.eps_sp),
            "ring_planet": summary(fr, self.eps_rp),
            "fault": self.fault.as_ref().map(|f| f.name.clone().unwrap_or_else(|| self.spec.clone())),
            "faulted_mesh": self.faulted_meshes.first(),
            "faulted_meshes": self.faulted_meshes,
            "planet_shown": self.planet + 1,
            "healthy": {
                "sun_planet": summary(hs, self.eps_sp),
                "ring_planet": summary(hr, self.eps_rp),
            },
            "warnings": self.warnings,
        })
    }

    fn text(&self) -> String {
        let (hs, fs) = self.sp();
        let (hr, fr) = self.rp();
        let mut s = String::new();
        let name = match &self.fault {
            None => "healthy".to_string(),
            Some(f) => f.name.clone().unwrap_or_else(|| self.spec.clone()),
        };
        let _ = writeln!(s, "fault: {name}");
        for (label, h, f, e) in [
            ("sun-planet ", hs, fs, self.eps_sp),
            ("ring-planet", hr, fr, self.eps_rp),
        ] {
            let _ = writeln!(
                s,
                "{label} (planet {}): contact ratio {e:.4}, mean {:.4e} N/m, min {:.4e}, max {:.4e} \
                 (healthy mean {:.4e}, min {:.4e})",
                self.planet + 1,
                f.mean(),
                f.min(),
                f.max(),
                h.mean(),
                h.min()
            );
        }
        if !self.faulted_meshes.is_empty() {
            let _ = writeln!(s, "faulted meshes: {}", self.faulted_meshes.join(", "));
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
        s
    }

    fn csv(&self, per_cycle: u32) -> String {
        let c = self.curves(per_cycle);
        let mut s = String::with_capacity(c.h.len() * 64);
        s.push_str("sun_angle_deg,h,healthy_n_per_m,faulted_n_per_m\n");
        for i in 0..c.h.len() {
            let _ = writeln!(
                s,
                "{:.6},{:.6},{:.6e},{:.6e}",
                c.sun_angle_deg[i], c.h[i], c.sun_planet_healthy[i], c.sun_planet_faulted[i]
            );
        }
        s
    }

    fn plot(&self, path: &Path, per_cycle: u32) -> Result<()> {
        let err =
            |e: &dyn std::fmt::Display| Error::Io(std::io::Error::other(format!("plot: {e}")));
        let cycles = self.cycles();
        let n = cycles * per_cycle;
        let xmax = 360.0 * cycles as f64 / self.z_sun as f64;
        let root = BitMapBackend::new(path, (1200, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let panels = root.split_evenly((2, 1));
        let name = match &self.fault {
            None => "healthy".to_string(),
            Some(f) => f.name.clone().unwrap_or_else(|| self.spec.clone()),
        };
        for (area, (title, (h, f))) in panels.iter().zip([
            ("Sun–planet mesh stiffness K_sp", self.sp()),
            ("Ring–planet mesh stiffness K_rp", self.rp()),
        ]) {
            let hc = curve_pieces(h, n, per_cycle, self.z_sun);
            let fc = curve_pieces(f, n, per_cycle, self.z_sun);
            let ys = || hc.iter().chain(&fc).flatten().map(|p| p.1);
            let lo = ys().fold(f64::INFINITY, f64::min);
            let hi = ys().fold(f64::NEG_INFINITY, f64::max);
            let pad = 0.08 * (hi - lo).max(1e-3);
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{title} (planet {}), fault: {name}", self.planet + 1),
                    ("sans-serif", 24),
                )
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..xmax, (lo - pad)..(hi + pad))
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc("Sun angle relative to carrier θs − θc (deg)")
                .y_desc("Mesh stiffness (10⁸ N/m)")
                .label_style(("sans-serif", 16))
                .draw()
                .map_err(|e| err(&e))?;
            let mut series = vec![(hc, BLUE, "healthy")];
            if !Arc::ptr_eq(h, f) {
                series.push((fc, RED, "cracked"));
            }
            for (pieces, colour, label) in series {
                // Smooth pieces thick, the jumps between them as thin vertical lines (a thick
                // polyline would draw miter spikes at the jumps).
                for w in pieces.windows(2) {
                    if let (Some(a), Some(b)) = (w[0].last(), w[1].first()) {
                        chart
                            .draw_series(LineSeries::new(vec![*a, *b], colour.stroke_width(1)))
                            .map_err(|e| err(&e))?;
                    }
                }
                let mut first = true;
                for piece in pieces {
                    let s = chart
                        .draw_series(LineSeries::new(piece, colour.stroke_width(2)))
                        .map_err(|e| err(&e))?;
                    if first {
                        s.label(label).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                        });
                        first = false;
                    }
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 16))
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
        Ok(())
    }
}

/// Samples of a table over `n` points (`per_cycle` per mesh cycle) as (sun angle deg,
/// K in 10⁸ N/m), split into smooth pieces at the table's jumps; each piece ends and the next
/// starts exactly at the jump.
fn curve_pieces(t: &MeshTable, n: u32, per_cycle: u32, z_sun: u32) -> Vec<Vec<(f64, f64)>> {
    let deg = |x: f64| 360.0 * x / z_sun as f64;
    let mut pieces = vec![Vec::new()];
    let mut prev: Option<f64> = None;
    for i in 0..=n {
        let x = i as f64 / per_cycle as f64;
        if let Some(p) = prev {
            let mut from = p;
            while let Some(j) = t.next_transition_after(from).filter(|&j| j <= x) {
                let eps = 1e-9;
                if let Some(cur) = pieces.last_mut() {
                    cur.push((deg(j), t.eval(j - eps) / 1e8));
                }
                pieces.push(vec![(deg(j), t.eval(j + eps) / 1e8)]);
                // Step past the jump (the unwrapped position may round back onto it).
                from = j + 1e-7;
            }
        }
        if let Some(cur) = pieces.last_mut() {
            cur.push((deg(x), t.eval(x) / 1e8));
        }
        prev = Some(x);
    }
    pieces.retain(|p| !p.is_empty());
    pieces
}

/// Run `gearsynth stiffness`.
pub fn run(args: &StiffnessArgs) -> Result<()> {
    let rep = compute(args)?;
    let outputs: Vec<crate::outfile::Output> = [("--csv", &args.csv), ("--plot", &args.plot)]
        .into_iter()
        .filter_map(|(flag, p)| {
            p.as_deref()
                .map(|path| crate::outfile::Output { flag, path })
        })
        .collect();
    crate::outfile::check_outputs(&outputs, &[&args.config], args.force)?;
    if let Some(p) = &args.csv {
        let text = rep.csv(args.samples_per_cycle);
        write_atomic("--csv", p, |tmp| {
            std::fs::write(tmp, text.as_bytes()).map_err(Error::from)
        })?;
    }
    if let Some(p) = &args.plot {
        write_atomic("--plot", p, |tmp| {
            rep.plot(tmp, args.samples_per_cycle.min(200))
        })?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rep.json())
                .map_err(|e| Error::Numerical(format!("JSON: {e}")))?
        );
    } else {
        print!("{}", rep.text());
    }
    Ok(())
}
