//! A recording that lays two runs over each other: the original and its replay on the same
//! `step` and `sim_time` timelines, one panel per signal with both runs' lines, and one panel
//! of their difference (`testbench replay`, docs/replay.md).

use crate::paths;
use crate::recorder::{APPLICATION_ID, RecorderError};
use rerun::blueprint::components::PanelState;
use rerun::blueprint::{Blueprint, ContainerLike, Horizontal, TextDocumentView, TimePanel, TimeSeriesView, Vertical};
use rerun::{Color, MediaType, RecordingStreamBuilder, Scalars, SeriesLines, TextDocument, TimeColumn};
use std::path::Path;

/// One line of a panel: `(step, value)` points.
#[derive(Debug, Clone)]
pub struct Line {
    /// Entity path, e.g. `original/y`.
    pub path: String,
    /// Legend.
    pub name: String,
    /// Colour.
    pub rgb: [u8; 3],
    /// Points.
    pub points: Vec<(u64, f64)>,
}

/// A panel: a title and its lines.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Title.
    pub title: String,
    /// Lines.
    pub lines: Vec<Line>,
}

/// Writes `panels` to `path`, with `summary` (markdown) beside them; steps are `period_s`
/// apart on `sim_time`.
pub fn write(path: &Path, name: &str, period_s: f64, panels: &[Panel], summary: &str) -> Result<(), RecorderError> {
    if !rerun::decide_logging_enabled(true) {
        return Err(RecorderError::Disabled);
    }
    let views: Vec<ContainerLike> = panels
        .iter()
        .map(|p| {
            TimeSeriesView::new(p.title.as_str())
                .with_contents(p.lines.iter().map(|l| l.path.clone()))
                .into()
        })
        .collect();
    let side: Vec<ContainerLike> = vec![TextDocumentView::new("replay").with_contents(["replay/summary"]).into()];
    let root =
        Horizontal::new([Vertical::new(views).into(), Vertical::new(side).into()]).with_column_shares([3.0, 1.0]);
    let blueprint = Blueprint::new(root)
        .with_time_panel(
            TimePanel::new()
                .with_timeline(paths::TIMELINE_SIM_TIME)
                .with_state(PanelState::Collapsed),
        )
        .with_auto_views(false);
    let rec = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_name(name)
        .with_blueprint(blueprint)
        .save(path)?;
    rec.log_static(
        "replay/summary",
        &TextDocument::new(summary).with_media_type(MediaType::markdown()),
    )?;
    for line in panels.iter().flat_map(|p| &p.lines) {
        rec.log_static(
            line.path.as_str(),
            &SeriesLines::new()
                .with_names([line.name.as_str()])
                .with_colors([Color::from_rgb(line.rgb[0], line.rgb[1], line.rgb[2])]),
        )?;
        let steps = line.points.iter().map(|p| p.0 as i64);
        let sim_ns = line
            .points
            .iter()
            .map(|p| crate::recorder::secs_to_ns(p.0 as f64 * period_s));
        rec.send_columns(
            line.path.as_str(),
            [
                TimeColumn::new_sequence(paths::TIMELINE_STEP, steps),
                TimeColumn::new_duration_nanos(paths::TIMELINE_SIM_TIME, sim_ns),
            ],
            Scalars::new(line.points.iter().map(|p| p.1)).columns_of_unit_batches()?,
        )?;
    }
    rec.flush_blocking().map_err(|e| RecorderError::Flush(e.to_string()))?;
    Ok(())
}
