//! View3D interop for `formfactors`: the `.vs3` control line, `--view3d-out`, `--sparse-out`,
//! `--enclosure` and `--exchange`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use radiosity::formfactor::FormFactorMatrix;
use radiosity::matrix::enclosure;
use radiosity::matrix::surfaces::{SurfaceGroups, SurfaceMatrix};
use radiosity::output::view3d::{write_sparse, write_view3d, Header, Selection};
use radiosity::scene::vs3::{self, Vs3Case};
use radiosity::scene::Scene;
use radiosity::solve::exchange::exchange_factors;

#[derive(Args, Clone, Default)]
pub struct View3dArgs {
    /// Write View3D's view factor file (its `out=0` text format: header, areas, the N×N
    /// matrix, emissivities).
    #[arg(long, value_name = "FILE")]
    pub view3d_out: Option<PathBuf>,
    /// Write the same matrix sparse: `i j F_ij sigma_ij` per nonzero entry after `#` lines
    /// (`numpy.loadtxt` reads it).
    #[arg(long, value_name = "FILE")]
    pub sparse_out: Option<PathBuf>,
    /// Condition the matrix for an enclosure (as `encl=1` in a .vs3).
    #[arg(long)]
    pub enclosure: bool,
    /// Report Hottel's exchange factors for grey surfaces (as `emit=1` in a .vs3).
    #[arg(long)]
    pub exchange: bool,
}

impl View3dArgs {
    /// The files these options write.
    pub fn outputs(&self) -> Vec<PathBuf> {
        self.view3d_out
            .iter()
            .chain(&self.sparse_out)
            .cloned()
            .collect()
    }
}

/// What the run will do with the matrix, from the options and a `.vs3` control line.
pub struct Plan {
    case: Option<Vs3Case>,
    header: Header,
    /// Input surface numbers of `row` and `col` (1-based), if restricted.
    row: Option<usize>,
    col: Option<usize>,
}

/// Reads the `.vs3` control line (if the scene is one) and prints what it asks for.
pub fn plan(args: &View3dArgs, scene: &Path) -> Result<Plan> {
    let case = match vs3::is_vs3(scene) {
        true => Some(vs3::read_case(scene)?),
        false => None,
    };
    let control = case.as_ref().map(|c| c.control.clone()).unwrap_or_default();
    let header = Header {
        title: case.as_ref().map(|c| c.title.clone()).unwrap_or_default(),
        enclosure: args.enclosure || control.enclosure,
        exchange: args.exchange || control.emit,
    };
    if let Some(c) = &case {
        say!(
            "view3d       '{}': encl={} emit={} row={} col={}",
            c.title,
            u8::from(control.enclosure),
            u8::from(control.emit),
            control.row,
            control.col
        );
        if !control.ignored.is_empty() {
            let list: Vec<String> = control
                .ignored
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect();
            say!(
                "             {}: View3D's integration and report settings, not used here (every entry has its own error bar)",
                list.join(" ")
            );
        }
    }
    Ok(Plan {
        case,
        header,
        row: (control.row > 0).then_some(control.row),
        col: (control.col > 0).then_some(control.col),
    })
}

/// The output index of input surface `number`, or an error naming it.
fn output_index(groups: &SurfaceGroups, number: usize, what: &str) -> Result<usize> {
    groups
        .number
        .iter()
        .position(|&n| n == number)
        .with_context(|| {
            format!("{what}={number} names a surface with no row of its own (an obstruction or a combined part)")
        })
}

/// Merges the patch matrix into output surfaces and writes the files asked for; returns
/// the lines to print once the whole output set is in place.
pub fn write(
    plan: &Plan,
    args: &View3dArgs,
    scene: &Scene,
    m: &FormFactorMatrix,
) -> Result<Vec<String>> {
    let mut done = Vec::new();
    let wanted = args.view3d_out.is_some() || args.sparse_out.is_some();
    if !(wanted || plan.header.enclosure || plan.header.exchange) {
        return Ok(done);
    }
    let groups = match &plan.case {
        Some(c) => SurfaceGroups::view3d(c, scene),
        None => SurfaceGroups::per_patch(scene),
    };
    let mut matrix = SurfaceMatrix::merge(scene, m, &groups);
    if plan.header.enclosure {
        let bounds = enclosure::unoccluded_bounds(scene, &groups, &matrix);
        let (conditioned, audit) = enclosure::condition(&matrix, &bounds)?;
        done.push(audit.summary());
        matrix = conditioned;
    }
    if plan.header.exchange {
        matrix =
            exchange_factors(&matrix, &groups.emissivity).context("computing exchange factors")?;
        done.push(format!(
            "exchange     Hottel's exchange factors of {} grey surfaces (ρ = 1 − ε), no error bars (NaN in the sparse file)",
            groups.len()
        ));
    }
    let selection = Selection {
        row: plan
            .row
            .map(|r| output_index(&groups, r, "row"))
            .transpose()?,
        col: plan
            .col
            .map(|c| output_index(&groups, c, "col"))
            .transpose()?,
    };
    if let Some(path) = &args.view3d_out {
        write_view3d(path, &plan.header, &groups, &matrix, &selection)
            .with_context(|| format!("writing {}", path.display()))?;
        done.push(format!(
            "wrote        {} (View3D text, {} surfaces)",
            path.display(),
            groups.len()
        ));
    }
    if let Some(path) = &args.sparse_out {
        write_sparse(path, &plan.header, &groups, &matrix, &selection)
            .with_context(|| format!("writing {}", path.display()))?;
        done.push(format!(
            "wrote        {} (sparse, {} surfaces)",
            path.display(),
            groups.len()
        ));
    }
    Ok(done)
}
