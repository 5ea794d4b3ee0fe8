//! PX4's flight modes by name: `vehicle_status.nav_state` values, the names and aliases
//! `--flight-modes` and `[ulog] flight_modes` accept.

/// PX4's `vehicle_status.nav_state` values (msg/VehicleStatus.msg, PX4 v1.14).
pub fn nav_state_name(v: u8) -> String {
    let n = match v {
        0 => "MANUAL",
        1 => "ALTCTL",
        2 => "POSCTL",
        3 => "AUTO_MISSION",
        4 => "AUTO_LOITER",
        5 => "AUTO_RTL",
        10 => "ACRO",
        12 => "DESCEND",
        13 => "TERMINATION",
        14 => "OFFBOARD",
        15 => "STAB",
        17 => "AUTO_TAKEOFF",
        18 => "AUTO_LAND",
        19 => "AUTO_FOLLOW_TARGET",
        20 => "AUTO_PRECLAND",
        21 => "ORBIT",
        22 => "AUTO_VTOL_TAKEOFF",
        _ => return format!("nav_state {v}"),
    };
    n.to_string()
}

/// The flight mode a name given by the user means (`[ulog] flight_modes`, `--flight-modes`):
/// a [`nav_state_name`] in any case, or an alias (`position` POSCTL, `altitude` ALTCTL,
/// `stabilized` STAB, `mission` AUTO_MISSION, `hold` or `loiter` AUTO_LOITER, `rtl`
/// AUTO_RTL, `takeoff` AUTO_TAKEOFF, `land` AUTO_LAND).
pub fn flight_mode(name: &str) -> Option<String> {
    let up = name.trim().to_ascii_uppercase();
    let alias = match up.as_str() {
        "POSITION" => "POSCTL",
        "ALTITUDE" => "ALTCTL",
        "STABILIZED" => "STAB",
        "MISSION" => "AUTO_MISSION",
        "HOLD" | "LOITER" => "AUTO_LOITER",
        "RTL" => "AUTO_RTL",
        "TAKEOFF" => "AUTO_TAKEOFF",
        "LAND" => "AUTO_LAND",
        other => other,
    };
    (0..=u8::MAX)
        .map(nav_state_name)
        .find(|n| !n.starts_with("nav_state") && n == alias)
}

/// The modes `names` mean, or what is wrong with one.
pub fn flight_modes(names: &[String]) -> Result<Vec<String>, String> {
    names
        .iter()
        .map(|n| {
            flight_mode(n).ok_or_else(|| {
                let known: Vec<String> = (0..=u8::MAX)
                    .map(nav_state_name)
                    .filter(|n| !n.starts_with("nav_state"))
                    .collect();
                format!(
                    "unknown flight mode {n:?} in ulog.flight_modes (expected one of {}, or \
                     position, altitude, stabilized, mission, hold, loiter, rtl, takeoff, land)",
                    known.join(", ")
                )
            })
        })
        .collect()
}
