//! `gearsynth modes --config F [--json]`: natural frequencies and Lin & Parker mode families of
//! the mean-stiffness model (Chen & Shao 2013 Eq. 4, Table 3).

use std::path::PathBuf;

use serde::Serialize;

use crate::config::ConfigFile;
use crate::error::Result;
use crate::model::{mean_mesh_stiffness, modes, PlanetaryModel};

/// Arguments of `gearsynth modes`.
#[derive(Debug, clap::Args)]
pub struct ModesArgs {
    /// Config file (TOML) with a `[gearbox]` section.
    #[arg(long)]
    pub config: PathBuf,
    /// Print JSON: {"modes": [{"freq_hz", "kind", "multiplicity"}]} sorted, 0 Hz rigid body first.
    #[arg(long)]
    pub json: bool,
}

/// One mode of the `--json` output.
#[derive(Debug, Serialize)]
pub struct JsonMode {
    /// Natural frequency (Hz).
    pub freq_hz: f64,
    /// Lin & Parker family: rotational (the rigid-body mode too), translational or planet.
    pub kind: &'static str,
    /// The 0 Hz rigid-body rotation (not in the JSON: its kind is rotational there).
    #[serde(skip)]
    pub rigid_body: bool,
    /// Multiplicity (2 for the degenerate translational modes).
    pub multiplicity: usize,
}

/// The `--json` output (also the Python package's `modes`).
#[derive(Debug, Serialize)]
pub struct JsonOut {
    /// Modes sorted by frequency, 0 Hz rigid body first.
    pub modes: Vec<JsonMode>,
    /// Mean sun–planet and ring–planet mesh stiffness (N/m).
    pub mean_mesh_stiffness_n_per_m: [f64; 2],
    /// Planets.
    pub planets: usize,
    /// Degrees of freedom, 3(N+3).
    pub dof: usize,
}

/// Modes of a loaded config (read from `source`).
pub fn compute_from(cfg: &ConfigFile, source: &str) -> Result<JsonOut> {
    let gb = cfg.gearbox().map_err(|e| e.in_file(source))?;
    let (ksp, krp) = mean_mesh_stiffness(&gb).map_err(|e| e.in_file(source))?;
    let model = PlanetaryModel::new(&gb, ksp, krp)?;
    let ms = modes(&model)?;
    Ok(JsonOut {
        modes: ms
            .iter()
            .map(|m| JsonMode {
                freq_hz: m.freq_hz,
                kind: m.kind.json_name(),
                multiplicity: m.multiplicity,
                rigid_body: m.kind == crate::model::ModeKind::RigidBody,
            })
            .collect(),
        mean_mesh_stiffness_n_per_m: [ksp, krp],
        planets: gb.planets,
        dof: model.ndof,
    })
}

/// Run `gearsynth modes`.
pub fn run(args: &ModesArgs) -> Result<()> {
    let src = args.config.display().to_string();
    let cfg = ConfigFile::load(&args.config)?;
    let out = compute_from(&cfg, &src)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&out).expect("modes serialise")
        );
    } else {
        let [ksp, krp] = out.mean_mesh_stiffness_n_per_m;
        println!(
            "{} planets, {} DOF; mean mesh stiffness k_sp = {:.4e} N/m, k_rp = {:.4e} N/m",
            out.planets, out.dof, ksp, krp
        );
        println!(
            "{:>4}  {:>11}  {:<14} {:>4}",
            "#", "freq (Hz)", "kind", "mult"
        );
        for (i, m) in out.modes.iter().enumerate() {
            let kind = if m.rigid_body { "rigid body" } else { m.kind };
            println!(
                "{:>4}  {:>11.1}  {:<14} {:>4}",
                i, m.freq_hz, kind, m.multiplicity
            );
        }
    }
    Ok(())
}
