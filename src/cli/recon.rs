//! `palpate recon`: a run's tactile contacts → point cloud (object frame) → surface mesh,
//! with coverage and distances to the ground truth.
use std::path::{Path, PathBuf};

use clap::Args;
use palpate::model::mesh_object::split_pose;
use palpate::object_file::read_mesh_object_file;
use palpate::recon::io::{write_cloud_file, write_mesh_file};
use palpate::recon::{
    cloud_from_log, evaluate, place_truth, recon_options_for_contacts, reconstruct, truth_for,
    CoverageOptions, DistanceOptions, ReconReport, TruthSource,
};

use super::CliError;

/// Options of `palpate recon`.
#[derive(Debug, Args)]
pub struct ReconArgs {
    /// The MCAP log.
    pub log: PathBuf,
    /// Output mesh: .ply (binary), .obj or .stl.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the tactile point cloud (object frame, normals into the object, times)
    /// as a binary .ply.
    #[arg(long, value_name = "CLOUD.ply")]
    pub points: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Ground-truth mesh file (.ply, .obj, .stl) in the cloud's frame, instead of the
    /// built-in object named in the log.
    #[arg(long, value_name = "FILE", conflicts_with = "object_mesh")]
    pub truth: Option<PathBuf>,
    /// A user object's mesh as the truth, in its own frame at --object-scale (placed at
    /// --object-pose, else taken to be the logged object).
    #[command(flatten)]
    pub object_mesh: super::object::ObjectMeshArgs,
    /// Keep the whole closed surface instead of trimming it to the touched part.
    #[arg(long)]
    pub watertight: bool,
    /// Poisson grid depth: 2^depth cells along the longest side (4 to 9).
    #[arg(long, default_value_t = 7)]
    pub depth: u32,
    /// Coverage distance (mm): truth area within it of a tactile point counts as covered.
    #[arg(long, default_value_t = 5.0)]
    pub coverage_mm: f64,
    /// Also write the cloud and the mesh as a Foxglove scene (MCAP: /recon/cloud,
    /// /recon/mesh, and /tf from world to the object frame); open it beside the run's log.
    #[arg(long, value_name = "SCENE.mcap")]
    pub mcap_out: Option<PathBuf>,
}

fn err(e: impl std::error::Error) -> CliError {
    CliError::from_err(&e)
}

fn check_writable_ext(path: &Path) -> Result<(), CliError> {
    palpate::recon::io::MeshFormat::from_path(path)
        .map(|_| ())
        .map_err(err)
}

/// Runs `palpate recon`.
pub fn recon(a: ReconArgs) -> Result<(), CliError> {
    check_writable_ext(&a.out)?;
    if let Some(p) = &a.points {
        check_writable_ext(p)?;
    }
    if !(a.coverage_mm.is_finite() && a.coverage_mm > 0.0) {
        return Err(CliError(format!(
            "--coverage-mm must be a positive number of millimetres, got {}",
            a.coverage_mm
        )));
    }
    let log = cloud_from_log(&a.log).map_err(err)?;
    if let Some(d) = &log.damage {
        eprintln!("warning: {d} (the contacts of every intact step were used)");
    }
    // Before the (long) reconstruction, so that a bad truth file fails fast.
    let truth = match &a.object_mesh.object_mesh {
        None => truth_for(&log.header, log.frame, a.truth.as_deref()).map_err(err)?,
        Some(path) => {
            let limits = palpate::model::MeshLimits::default();
            let scale = a.object_mesh.object_scale.unwrap_or(1.0);
            let file = read_mesh_object_file(path, scale, &limits).map_err(err)?;
            for w in file.warnings() {
                eprintln!("warning: {}: {w}", path.display());
            }
            let pose = a.object_mesh.pose()?.map(split_pose);
            let source = TruthSource::ObjectMesh(path.clone());
            Some(place_truth(file.mesh, pose, &log.header, log.frame, source))
        }
    };
    let mut opts = recon_options_for_contacts();
    opts.poisson.depth = a.depth;
    opts.poisson.watertight = a.watertight;
    let rec = reconstruct(&log.cloud, &opts)
        .map_err(|e| CliError(format!("cannot reconstruct {}: {e}", a.log.display())))?;
    write_mesh_file(&a.out, &rec.mesh).map_err(err)?;
    if let Some(p) = &a.points {
        write_cloud_file(p, &log.cloud).map_err(err)?;
    }
    if let Some(p) = &a.mcap_out {
        palpate::recon::scene::write_scene_mcap(
            p,
            &log.cloud,
            &rec.mesh,
            log.frame,
            (log.header.object_pos, log.header.object_quat),
        )
        .map_err(err)?;
    }
    let cov = CoverageOptions {
        distance: a.coverage_mm * 1e-3,
        ..CoverageOptions::default()
    };
    let report = evaluate(
        &log.cloud,
        &rec.mesh,
        log.frame,
        truth.as_ref(),
        log.header.duration,
        &cov,
        &DistanceOptions::default(),
    )
    .map_err(|e| CliError(format!("cannot compare with the ground truth: {e}")))?;
    if a.json {
        let text = serde_json::to_string(&report)
            .map_err(|e| CliError(format!("cannot encode the report: {e}")))?;
        super::print_line(&text)
    } else {
        super::print_line(&text_report(&a, &report))
    }
}

fn text_report(a: &ReconArgs, r: &ReconReport) -> String {
    let mut s = format!(
        "{}: {} tactile points ({} frame) -> {} vertices, {} faces, written to {}",
        a.log.display(),
        r.points,
        r.frame.name(),
        r.vertices,
        r.faces,
        a.out.display()
    );
    let opt = |v: Option<f64>, digits: usize| {
        v.map_or_else(|| "n/a".to_string(), |x| format!("{x:.digits$}"))
    };
    match &r.truth {
        None => s.push_str("\nno ground truth (the log's object is not built in; use --truth)"),
        Some(_) => {
            s.push_str(&format!(
                "\ncoverage within {} mm: {}\nChamfer: {} mm (mesh->truth {} mm, truth->mesh {} mm)\nHausdorff: {} mm",
                r.coverage_distance_mm,
                opt(r.coverage, 4),
                opt(r.chamfer_mm, 2),
                opt(r.mesh_to_truth_mm, 2),
                opt(r.truth_to_mesh_mm, 2),
                opt(r.hausdorff_mm, 2),
            ));
            let m = r.milestones.values();
            if m.iter().any(Option::is_some) {
                s.push_str(&format!(
                    "\ncoverage after 10 / 25 / 50 s: {} / {} / {}",
                    opt(m[0], 4),
                    opt(m[1], 4),
                    opt(m[2], 4)
                ));
            }
        }
    }
    s
}
