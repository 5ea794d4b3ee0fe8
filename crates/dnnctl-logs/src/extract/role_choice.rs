//! Which topic fills each role (pose, reference, command), and why: a topic named by a flag
//! or the mapping file; else `dnnctl fly`'s name when its type can fill the role; else, by
//! elimination, the only candidate of a capable type among the topics not yet taken (the
//! reference may also be told apart by its name). A role left unfilled, or filled by a topic
//! that cannot serve it, is an error that lists every topic with its schema and count.

use std::path::Path;

use super::{listing, normalize_type, Role, TopicData};
use crate::mapping::Mapping;
use crate::series::RoleSource;
use crate::LogError;

/// The topic index and [`RoleSource`] of each role, in the order pose, reference, command.
pub(super) fn choose(
    path: &Path,
    topics: &[TopicData],
    mapping: &Mapping,
) -> Result<([RoleSource; 3], [usize; 3]), LogError> {
    let mut chosen: [Option<(usize, String)>; 3] = [None, None, None];
    let roles = [Role::Pose, Role::Reference, Role::Command];
    let capable = |t: &TopicData, r: Role| match &t.decoder {
        Ok((_, s)) => match r {
            Role::Command => s.command.is_some(),
            _ => s.position.is_some(),
        },
        Err(_) => false,
    };
    let find = |name: &str| topics.iter().position(|t| t.topic == name);
    for (k, r) in roles.iter().enumerate() {
        let explicit = match r {
            Role::Pose => &mapping.pose.topic,
            Role::Reference => &mapping.reference.topic,
            Role::Command => &mapping.command.topic,
        };
        if let Some(name) = explicit {
            let i = find(name).ok_or_else(|| LogError::Topic {
                path: path.to_path_buf(),
                what: format!("the {} topic {name} is not in the log", r.name()),
                topics: listing(topics),
            })?;
            chosen[k] = Some((i, "flag or mapping".into()));
        }
    }
    let defaults: [&[&str]; 3] = [&["/odom", "/pose"], &["/reference"], &["/cmd_vel"]];
    for k in 0..3 {
        if chosen[k].is_none() {
            for d in defaults[k] {
                if let Some(i) = find(d) {
                    if capable(&topics[i], roles[k]) {
                        chosen[k] = Some((i, "default (dnnctl fly's name)".into()));
                        break;
                    }
                }
            }
        }
    }
    // Auto: a role left with exactly one candidate among the unclaimed topics. The
    // reference may also be told apart by its name.
    let hints = ["ref", "setpoint", "target", "goal", "desired", "trajectory"];
    let ignore = ["/ground_truth"];
    for _ in 0..3 {
        for k in [2usize, 1, 0] {
            if chosen[k].is_some() {
                continue;
            }
            let taken: Vec<usize> = chosen.iter().flatten().map(|(i, _)| *i).collect();
            let cands: Vec<usize> = (0..topics.len())
                .filter(|i| {
                    !taken.contains(i)
                        && !ignore.contains(&topics[*i].topic.as_str())
                        && capable(&topics[*i], roles[k])
                        && topics[*i].count > 0
                        // A Vector3Stamped can be a command or a position: never auto.
                        && normalize_type(&topics[*i].schema) != "geometry_msgs/Vector3Stamped"
                })
                .collect();
            let named: Vec<usize> = cands
                .iter()
                .copied()
                .filter(|i| {
                    let t = topics[*i].topic.to_lowercase();
                    hints.iter().any(|h| t.contains(h))
                })
                .collect();
            let pick = match roles[k] {
                Role::Reference if named.len() == 1 => Some((named[0], "by its name")),
                Role::Pose if cands.len() == 1 => Some((cands[0], "the only candidate")),
                Role::Pose => {
                    let unnamed: Vec<usize> = cands
                        .iter()
                        .copied()
                        .filter(|i| !named.contains(i))
                        .collect();
                    if unnamed.len() == 1 && chosen[1].is_some() {
                        Some((unnamed[0], "the only candidate"))
                    } else {
                        None
                    }
                }
                _ if cands.len() == 1 && k == 2 => Some((cands[0], "the only candidate")),
                _ => None,
            };
            if let Some((i, why)) = pick {
                chosen[k] = Some((i, format!("auto ({why} of type {})", topics[i].schema)));
            }
        }
    }
    let mut role_sources: [RoleSource; 3] = Default::default();
    let mut picks = [0usize; 3];
    for k in 0..3 {
        let (i, why) = chosen[k].clone().ok_or_else(|| LogError::Topic {
            path: path.to_path_buf(),
            what: format!(
                "cannot tell which topic is the {}: none has dnnctl fly's name ({}) and the types \
                 leave more than one choice or none; name it with --{}-topic or in a mapping file",
                roles[k].name(),
                defaults[k].join(" or "),
                roles[k].name()
            ),
            topics: listing(topics),
        })?;
        let t = &topics[i];
        let (_, slots) = t.decoder.as_ref().map_err(|e| LogError::Schema {
            path: path.to_path_buf(),
            topic: t.topic.clone(),
            schema: t.schema.clone(),
            what: format!("cannot be the {}: {e}", roles[k].name()),
        })?;
        if !capable(t, roles[k]) {
            return Err(LogError::Schema {
                path: path.to_path_buf(),
                topic: t.topic.clone(),
                schema: t.schema.clone(),
                what: format!(
                    "cannot be the {}: the type has no {} fields (name them in a mapping file)",
                    roles[k].name(),
                    if roles[k] == Role::Command {
                        "command"
                    } else {
                        "position"
                    }
                ),
            });
        }
        if let Some((m, e)) = &t.error {
            return Err(LogError::Decode {
                path: path.to_path_buf(),
                topic: t.topic.clone(),
                message: *m,
                what: e.clone(),
            });
        }
        if t.count == 0 {
            return Err(LogError::Topic {
                path: path.to_path_buf(),
                what: format!("the {} topic {} has no messages", roles[k].name(), t.topic),
                topics: listing(topics),
            });
        }
        let _ = &t.schema_encoding;
        role_sources[k] = RoleSource {
            source: t.topic.clone(),
            schema: t.schema.clone(),
            fields: slots.paths.clone(),
            chosen_by: why,
            messages: t.count,
            ..Default::default()
        };
        picks[k] = i;
    }
    Ok((role_sources, picks))
}
