//! The default layout of a recording: one time-series panel per question an engineer asks.

use crate::paths;
use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, SelectionPanel, TextDocumentView, TextLogView, TimePanel, TimeSeriesView,
    Vertical,
};

/// Titles of the panels, in order from the top.
pub const PANEL_TITLES: [&str; 5] = [
    "y and reference",
    "spring length L",
    "u commanded and applied",
    "Q_L and rule activity",
    "timing",
];

/// Title of the panel of a plant's named outputs, below the others (FMU plants only).
pub const PLANT_OUTPUTS_TITLE: &str = "plant outputs";

/// The blueprint: y and reference, L, u commanded and applied, Q_L and rule activity,
/// timing (one panel each, stacked), beside the run info and the events log; the time panel
/// on `sim_time`, following the newest data, collapsed to its play bar (as the selection
/// panel), so the plots get the room. With `plant_outputs`, a sixth panel holds the plant's
/// named outputs (`plant/outputs/**`).
pub fn default_blueprint(plant_outputs: bool) -> Blueprint {
    let mut views: Vec<ContainerLike> = vec![
        TimeSeriesView::new(PANEL_TITLES[0])
            .with_contents([paths::Y.path, paths::Y_MEASURED.path, paths::REFERENCE.path])
            .into(),
        TimeSeriesView::new(PANEL_TITLES[1])
            .with_contents([paths::SPRING_LENGTH.path])
            .into(),
        TimeSeriesView::new(PANEL_TITLES[2])
            .with_contents([paths::U_CMD.path, paths::U_APPLIED.path, paths::U_HELD.path])
            .into(),
        TimeSeriesView::new(PANEL_TITLES[3])
            .with_contents([paths::Q_L.path.to_string(), format!("{}/**", paths::RULES_PREFIX)])
            .into(),
        // The miss counter is not on the microsecond scale: it stays in the tree, and each
        // miss is an event.
        TimeSeriesView::new(PANEL_TITLES[4])
            .with_contents([
                paths::ROUND_TRIP_US.path.to_string(),
                paths::WAKEUP_ERROR_US.path.to_string(),
                paths::CONTROLLER_EXEC_US.path.to_string(),
                format!("{}/**", paths::BRIDGE_TIMING_PREFIX),
            ])
            .into(),
    ];
    if plant_outputs {
        views.push(
            TimeSeriesView::new(PLANT_OUTPUTS_TITLE)
                .with_contents([format!("{}/**", paths::PLANT_OUTPUTS_PREFIX)])
                .into(),
        );
    }
    let side: Vec<ContainerLike> = vec![
        TextDocumentView::new("run").with_contents([paths::RUN_INFO]).into(),
        TextLogView::new("events")
            .with_contents([paths::EVENTS, paths::MONITOR_LOG])
            .into(),
    ];
    let root =
        Horizontal::new([Vertical::new(views).into(), Vertical::new(side).into()]).with_column_shares([3.0, 1.0]);
    Blueprint::new(root)
        .with_time_panel(
            TimePanel::new()
                .with_timeline(paths::TIMELINE_SIM_TIME)
                .with_play_state(PlayState::Following)
                .with_state(PanelState::Collapsed),
        )
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_auto_views(false)
}
