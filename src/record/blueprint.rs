//! The layouts a recording opens with in the viewer.

/// The layout the recording opens with: the bed beside the time series and
/// the event log, paused at the start of the `particle` timeline (or
/// following the latest data, for live viewing).
pub fn blueprint(follow: bool) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, Horizontal, Spatial2DView, TextLogView, TimePanel, TimeSeriesView, Vertical,
        components::PlayState,
    };
    Blueprint::new(Horizontal::new([
        Spatial2DView::new("bed").with_origin("/world").into(),
        Vertical::new([
            TimeSeriesView::new("metrics")
                .with_origin("/metrics")
                .into(),
            TimeSeriesView::new("solver").with_origin("/solver").into(),
            TextLogView::new("events").with_origin("/log").into(),
        ])
        .into(),
    ]))
    .with_time_panel(
        TimePanel::new()
            .with_timeline("particle")
            .with_play_state(if follow {
                PlayState::Following
            } else {
                PlayState::Paused
            }),
    )
}

/// The layout of a comparison (`granrec compare`): the beds of the methods
/// side by side (`ca/world`, `cd/world`, …) above one plot each of ρ, z and
/// a of every method against the number of disks, and the event logs; on
/// the shared `particle` timeline, so both beds show the same number of
/// disks.
pub fn compare_blueprint(methods: &[&str], follow: bool) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView, TextLogView,
        TimePanel, TimeSeriesView, Vertical,
        components::{PanelState, PlayState},
    };
    let beds = methods.iter().map(|m| {
        Spatial2DView::new(*m)
            .with_origin(format!("/{m}/world"))
            .into()
    });
    let plot = |title: &str, entity: &str| {
        TimeSeriesView::new(title)
            .with_origin("/")
            .with_contents(methods.iter().map(|m| format!("+ /{m}/metrics/{entity}")))
            .into()
    };
    Blueprint::new(Vertical::new([
        Horizontal::new(beds).into(),
        Horizontal::new([
            plot("ρ against disks", "rho"),
            plot("z against disks", "z"),
            plot("a against disks", "anisotropy"),
            TextLogView::new("events")
                .with_origin("/")
                .with_contents(methods.iter().map(|m| format!("+ /{m}/log/**")))
                .into(),
        ])
        .into(),
    ]))
    // The beds and plots get the window; the blueprint, selection and time
    // panels open collapsed (the time panel to its timeline bar).
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
    .with_time_panel(
        TimePanel::new()
            .with_state(PanelState::Collapsed)
            .with_timeline("particle")
            .with_play_state(if follow {
                PlayState::Following
            } else {
                PlayState::Paused
            }),
    )
}
