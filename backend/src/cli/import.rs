//! `brickplan import`: an LDraw model, a `.vox` model or a task graph as a shape.

use super::*;

#[derive(Debug, Args)]
pub(super) struct ImportArgs {
    /// An LDraw model (`.ldr`, `.mpd`), a MagicaVoxel `.vox` file or a
    /// StableLego task graph (`.json`).
    pub(super) model: PathBuf,
    /// The shape file to write.
    #[arg(short, long, value_name = "SHAPE.json")]
    pub(super) output: PathBuf,
    /// The shape's name (default: an LDraw model's own, else the file's stem).
    #[arg(long)]
    pub(super) name: Option<String>,
    /// LDraw: also write the author's order as a plan (its colours kept).
    #[arg(long, value_name = "PLAN.json")]
    pub(super) plan_out: Option<PathBuf>,
    /// LDraw: import the supported bricks and list what was left out,
    /// rather than fail listing every unsupported line.
    #[arg(long)]
    pub(super) skip_unsupported: bool,
}

pub(super) fn import_ldraw(a: ImportArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    let library = Library::standard();
    let m = read_model(&a.model, &library, a.skip_unsupported, a.name.as_deref())?;
    let answer = ops::import_answer(&m, &library);
    io::write(&a.output, &io::json_text(&answer.shape, false))?;
    if let Some(p) = &a.plan_out {
        io::write(p, &io::json_text(&answer.plan, true))?;
    }
    let d = m.shape.dims();
    write!(
        out,
        "imported {} bricks in {} step{} ({} voxels, {}x{}x{}) into {}",
        m.plan.steps.len(),
        m.steps.len(),
        if m.steps.len() == 1 { "" } else { "s" },
        m.shape.voxels.len(),
        d.x,
        d.y,
        d.z,
        a.output.display()
    )?;
    match &a.plan_out {
        Some(p) => writeln!(out, "; the author's order into {}", p.display())?,
        None => writeln!(out)?,
    }
    report_dropped(out, &m.dropped)?;
    Ok(0)
}

pub(super) fn import(a: ImportArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    if io::is_ldraw(&a.model) {
        return import_ldraw(a, out);
    }
    if a.plan_out.is_some() || a.skip_unsupported {
        return Err(InputError(format!(
            "{}: --plan-out and --skip-unsupported are for LDraw models (.ldr, .mpd)",
            a.model.display()
        ))
        .into());
    }
    let name = a.name.clone().unwrap_or_else(|| {
        a.model
            .file_stem()
            .map_or("model".into(), |s| s.to_string_lossy().into_owned())
    });
    let is_vox = a
        .model
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("vox"));
    let shape = if is_vox {
        let bytes = io::read_bytes(&a.model, io::DOCUMENT_MAX_BYTES)?;
        brickplan_shared::format::vox::read_vox(&bytes, &name)
            .map_err(|e| InputError(format!("{}: {e}", a.model.display())))?
    } else {
        let mut s = io::shape(&a.model, &Library::standard())?;
        s.name = name;
        s
    };
    let doc = brickplan_shared::format::shape::write_shape(&shape);
    io::write(&a.output, &io::json_text(&doc, false))?;
    writeln!(
        out,
        "imported {} voxels ({}x{}x{}) into {}",
        shape.voxels.len(),
        shape.dims().x,
        shape.dims().y,
        shape.dims().z,
        a.output.display()
    )?;
    Ok(0)
}
