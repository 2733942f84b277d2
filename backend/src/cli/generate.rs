//! `brickplan generate`: random buildable shapes with witness plans.

use super::*;

#[derive(Debug, Args)]
pub(super) struct GenerateArgs {
    /// Number of shapes.
    #[arg(long)]
    pub(super) count: usize,
    /// Largest number of bricks per shape (each shape draws its length in 1..=N).
    #[arg(long, default_value_t = 30)]
    pub(super) max_steps: usize,
    /// Seed; shape i uses a stream derived from it.
    #[arg(long, default_value_t = 0)]
    pub(super) seed: u64,
    /// Workspace to grow in, `X,Y,Z`.
    #[arg(long, default_value = "20,20,10", value_parser = parse_size)]
    pub(super) size: [u32; 3],
    /// Name prefix of the shapes.
    #[arg(long, default_value = "gen")]
    pub(super) prefix: String,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    pub(super) library: Option<PathBuf>,
    /// Inventory `{"<id>": count}`; the paper's counts by default.
    #[arg(long, value_name = "INV.json")]
    pub(super) inventory: Option<PathBuf>,
    /// Output folder (created).
    #[arg(short, long, value_name = "DIR")]
    pub(super) output: PathBuf,
}

pub(super) fn generate(a: GenerateArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    io::at_least_one(a.count, "--count")?;
    let max_steps = io::at_least_one(a.max_steps, "--max-steps")?;
    let (library, lib_inv) = io::library(a.library.as_deref())?;
    let inventory = io::inventory(a.inventory.as_deref(), &library, lib_inv)?
        .unwrap_or_else(|| Inventory::paper(&library));
    let dims = Dims::new(a.size[0], a.size[1], a.size[2])
        .map_err(|e| InputError(e.at("--size").to_string()))?;
    io::create_dir(&a.output)?;
    let analyzer = Analyzer::new();
    let width = a.count.saturating_sub(1).max(1).to_string().len().max(3);
    for i in 0..a.count {
        let name = format!("{}_{:0width$}", a.prefix, i);
        let generated = ops::generate_one(
            &name,
            &library,
            &inventory,
            dims,
            max_steps,
            (a.seed, i),
            &analyzer,
        )
        .map_err(|e| InputError(format!("{name}: {e}")))?;
        let shape_path = a.output.join(format!("{name}.shape.json"));
        io::write(&shape_path, &io::json_text(&generated.shape, false))?;
        let plan_path = a.output.join(format!("{name}.plan.json"));
        io::write(&plan_path, &io::json_text(&generated.plan, true))?;
    }
    writeln!(
        out,
        "generated {} shapes in {}",
        a.count,
        a.output.display()
    )?;
    Ok(0)
}
