//! Evaluate's notes on flights that stop, and a log's own duration.

use super::*;

fn summary(stop: StopReason) -> FlightSummary {
    FlightSummary {
        trajectory: "circle".into(),
        controller: "DNN0".into(),
        seed: 3,
        stop,
        mae_m: None,
    }
}

#[test]
fn a_flight_that_stops_is_a_note_saying_how_and_when() {
    assert_eq!(unfinished_note(&summary(StopReason::Finished), 5.0), None);
    let left = StopReason::LeftFlightBox {
        t_s: 12.5,
        position_m: [20.5, 0.0, 2.0],
    };
    let (note, scored) = unfinished_note(&summary(left), 5.0).unwrap();
    assert!(scored);
    assert!(
        note.starts_with(
            "DNN0 on circle (seed 3) did not finish: it left the flight box at t = 12.50 s"
        ) && note.contains("after 7.50 s of scoring"),
        "{note}"
    );
    let crashed = StopReason::Crashed {
        t_s: 0.91,
        speed_m_s: 3.0,
    };
    let (note, scored) = unfinished_note(&summary(crashed), 5.0).unwrap();
    assert!(!scored);
    assert!(
        note.contains("crashed at t = 0.91 s") && note.contains("it has no row"),
        "{note}"
    );
}

#[test]
fn a_logs_own_duration_is_scored_after_the_hover() {
    let p = Path::new("l.mcap");
    assert_eq!(log_scored_s(p, 30.0, 5.0).unwrap(), 25.0);
    for (d, h) in [(5.0, 5.0), (3.0, 5.0), (2000.0, 5.0)] {
        let e = log_scored_s(p, d, h).unwrap_err().to_string();
        assert!(e.contains("l.mcap") && e.contains("give --duration"), "{e}");
    }
}
