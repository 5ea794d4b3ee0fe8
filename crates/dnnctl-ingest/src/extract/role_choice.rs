//! Which topic fills each role (pose, reference, command), and why: a topic named by a flag
//! or the mapping file; else `dnnctl fly`'s name when its type can fill the role; else, by
//! elimination, the only candidate of a capable type among the topics not yet taken (the
//! reference may also be told apart by its name). A role left unfilled, or filled by a topic
//! that cannot serve it, is an error that lists every topic with its schema and count.
//! Also what a chosen topic gives its role: the child frame and rows it reads, and the frame
//! its velocity is in.

use std::path::Path;

use super::types::default_spec;
use super::{normalize_type, TopicData};
use crate::mapping::{Frame, Mapping};
use crate::series::RoleSource;
use crate::IngestError;
use crate::TopicListing;
use dnnctl_logs::LogError;

/// The roles chosen: each role's [`RoleSource`], the topic index of each role read (pose and
/// reference, then the command unless the log is a tracking log), and why the log has no
/// command when it has none.
pub(super) struct Choice {
    pub sources: [RoleSource; 3],
    pub picks: Vec<usize>,
    pub no_commands: Option<String>,
}

/// The source of the command role in a tracking log (the same as a CSV tracking log's).
pub const NO_COMMAND_SOURCE: &str = "none (a tracking log)";

/// Each role's topic: named by a flag or the mapping, else by dnnctl fly's or the paper's
/// names, else the only candidate of its type; then checked (decodable, capable, with
/// messages). A log without a command ([`no_commands`]) is a tracking log: pose and
/// reference only.
pub(super) fn choose(
    path: &Path,
    topics: &[TopicData],
    mapping: &Mapping,
) -> Result<Choice, IngestError> {
    let mut chosen = named(path, topics, mapping)?;
    by_default_names(topics, &mut chosen);
    let no_commands = no_commands(path, topics, mapping, &chosen)?;
    let wanted = if no_commands.is_some() {
        chosen[2] = None;
        2
    } else {
        3
    };
    by_type(topics, &mut chosen, wanted);
    let (mut sources, picks) = checked(path, topics, chosen, wanted)?;
    if let Some(why) = &no_commands {
        sources[2] = RoleSource {
            source: NO_COMMAND_SOURCE.into(),
            chosen_by: why.clone(),
            ..Default::default()
        };
    }
    Ok(Choice {
        sources,
        picks,
        no_commands,
    })
}

/// Why the log has no command, or `None` when it has one: the mapping says so (`[command]
/// none = true`), or no command topic is named, none has dnnctl fly's or the paper's name and
/// no topic of a command type has messages. A mapping that says where the command is
/// (its fields, stamp or signs) makes that last case an error, not a tracking log.
fn no_commands(
    path: &Path,
    topics: &[TopicData],
    mapping: &Mapping,
    chosen: &Chosen,
) -> Result<Option<String>, IngestError> {
    if mapping.command.none {
        return Ok(Some(crate::mapping::NONE_BY_MAPPING.into()));
    }
    let absent = chosen[2].is_none()
        && !topics
            .iter()
            .any(|t| t.count > 0 && capable(t, Role::Command));
    if !absent {
        return Ok(None);
    }
    if mapping.command.expects_command() {
        return Err(IngestError::Topic {
            path: path.to_path_buf(),
            what: "the log has no command: no topic has a command type (geometry_msgs/Twist, \
                   TwistStamped or Vector3Stamped) with messages, but the mapping's [command] \
                   says where one is; name its topic with --command-topic and \
                   --command-fields, or in a mapping file"
                .into(),
            topics: listing(topics),
        });
    }
    let has: Vec<String> = topics
        .iter()
        .map(|t| format!("{} ({}, {} messages)", t.topic, t.schema, t.count))
        .collect();
    Ok(Some(format!(
        "no command topic: no {} and no topic of a command type (geometry_msgs/Twist, \
         TwistStamped or Vector3Stamped) with messages among the log's {}: a tracking log, pose \
         and reference only",
        DEFAULTS[2].join(" or "),
        has.join(", ")
    )))
}

const ROLES: [Role; 3] = [Role::Pose, Role::Reference, Role::Command];

/// dnnctl fly's names of the roles.
const DEFAULTS: [&[&str]; 3] = [&["/odom", "/pose"], &["/reference"], &["/cmd_vel"]];

/// A role chosen: the topic's index and why.
type Chosen = [Option<(usize, String)>; 3];

/// Whether a topic's type can fill a role.
fn capable(t: &TopicData, r: Role) -> bool {
    match &t.decoder {
        Ok((_, s)) => match r {
            Role::Command => s.command.is_some(),
            _ => s.position.is_some(),
        },
        Err(_) => false,
    }
}

fn find(topics: &[TopicData], name: &str) -> Option<usize> {
    topics.iter().position(|t| t.topic == name)
}

/// The roles whose topic a flag or the mapping names.
fn named(path: &Path, topics: &[TopicData], mapping: &Mapping) -> Result<Chosen, IngestError> {
    let mut chosen: Chosen = [None, None, None];
    let roles = ROLES;
    for (k, r) in roles.iter().enumerate() {
        let explicit = match r {
            Role::Pose => &mapping.pose.topic,
            Role::Reference => &mapping.reference.topic,
            Role::Command => &mapping.command.topic,
        };
        if let Some(name) = explicit {
            let i = find(topics, name).ok_or_else(|| IngestError::Topic {
                path: path.to_path_buf(),
                what: format!("the {} topic {name} is not in the log", r.name()),
                topics: listing(topics),
            })?;
            chosen[k] = Some((i, "flag or mapping".into()));
        }
    }
    Ok(chosen)
}

/// The roles left, by dnnctl fly's names or the paper's.
fn by_default_names(topics: &[TopicData], chosen: &mut Chosen) {
    let (defaults, roles) = (DEFAULTS, ROLES);
    // The paper's setup (a Bebop 2 under Vicon, ROS 1): vicon_bridge's `/vicon/<name>/<name>`
    // is the measured pose, bebop_autonomy's `/bebop/cmd_vel` the command.
    let paper: [&[&str]; 3] = [&["/vicon/*/*"], &[], &["/bebop/cmd_vel"]];
    let vicon = |t: &str| {
        let parts: Vec<&str> = t.split('/').collect();
        matches!(parts.as_slice(), ["", "vicon", a, b] if a == b && !a.is_empty())
    };
    for k in 0..3 {
        if chosen[k].is_none() {
            let tagged = defaults[k]
                .iter()
                .map(|d| (*d, "default (dnnctl fly's name)"))
                .chain(
                    paper[k]
                        .iter()
                        .map(|d| (*d, "default (the paper's Bebop/Vicon name)")),
                );
            for (d, why) in tagged {
                let found = if d.contains('*') {
                    topics
                        .iter()
                        .position(|t| vicon(&t.topic) && capable(t, roles[k]))
                } else {
                    find(topics, d)
                };
                if let Some(i) = found {
                    if capable(&topics[i], roles[k]) {
                        chosen[k] = Some((i, why.into()));
                        break;
                    }
                }
            }
        }
    }
}

/// Auto: a role left with exactly one candidate among the unclaimed topics. The reference may
/// also be told apart by its name.
/// Only the first `wanted` roles are chosen (2 in a tracking log: no command).
fn by_type(topics: &[TopicData], chosen: &mut Chosen, wanted: usize) {
    let roles = ROLES;
    let hints = ["ref", "setpoint", "target", "goal", "desired", "trajectory"];
    let ignore = ["/ground_truth"];
    for _ in 0..3 {
        for k in [2usize, 1, 0] {
            if k >= wanted || chosen[k].is_some() {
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
}

/// The first `wanted` roles' choices checked: there is one, its topic decodes, has the
/// role's fields and messages. Returns the role sources and the topic index of each.
fn checked(
    path: &Path,
    topics: &[TopicData],
    chosen: Chosen,
    wanted: usize,
) -> Result<([RoleSource; 3], Vec<usize>), IngestError> {
    let (defaults, roles) = (DEFAULTS, ROLES);
    let mut role_sources: [RoleSource; 3] = Default::default();
    let mut picks = vec![0usize; wanted];
    for k in 0..wanted {
        let (i, why) = chosen[k].clone().ok_or_else(|| IngestError::Topic {
            path: path.to_path_buf(),
            what: format!(
                "cannot tell which topic is the {}: none has dnnctl fly's name ({}) and the types \
                 leave more than one choice or none; name it with --{}-topic or in a mapping file{}",
                roles[k].name(),
                defaults[k].join(" or "),
                roles[k].name(),
                if roles[k] == Role::Command {
                    " (or, for a log without commands, [command] none = true)"
                } else {
                    ""
                }
            ),
            topics: listing(topics),
        })?;
        let t = &topics[i];
        let (_, slots) = t.decoder.as_ref().map_err(|e| {
            IngestError::Log(LogError::Schema {
                path: path.to_path_buf(),
                topic: t.topic.clone(),
                schema: t.schema.clone(),
                what: format!("cannot be the {}: {e}", roles[k].name()),
            })
        })?;
        if !capable(t, roles[k]) {
            return Err(IngestError::Log(LogError::Schema {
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
            }));
        }
        if let Some((m, e)) = &t.error {
            return Err(IngestError::Decode {
                path: path.to_path_buf(),
                topic: t.topic.clone(),
                message: *m,
                what: e.clone(),
            });
        }
        if t.count == 0 {
            return Err(IngestError::Topic {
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

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Role {
    Pose,
    Reference,
    Command,
}

impl Role {
    pub(super) fn name(self) -> &'static str {
        match self {
            Role::Pose => "pose",
            Role::Reference => "reference",
            Role::Command => "command",
        }
    }
}

pub(super) fn listing(topics: &[TopicData]) -> Vec<TopicListing> {
    topics
        .iter()
        .map(|t| TopicListing {
            topic: t.topic.clone(),
            schema: if t.schema.is_empty() {
                "(no schema)".into()
            } else {
                t.schema.clone()
            },
            encoding: t.encoding.clone(),
            count: t.count,
        })
        .collect()
}

/// The index into the topic's `children` of the child frame a role reads: the role's own
/// (`child_frame` in its mapping section), else the topic's only one.
pub(super) fn role_child(t: &TopicData, mapping: &Mapping, role: Role) -> Option<usize> {
    let own = match role {
        Role::Pose => mapping.pose.child_frame.as_ref(),
        Role::Reference => mapping.reference.child_frame.as_ref(),
        Role::Command => None,
    };
    own.and_then(|c| t.children.iter().position(|x| x == c))
        .or((t.children.len() == 1).then_some(0))
}

/// The number of rows a role reads from its topic (those of its child frame).
pub(super) fn role_rows(t: &TopicData, mapping: &Mapping, role: Role) -> usize {
    match role_child(t, mapping, role) {
        Some(c) if t.children.len() > 1 => {
            t.row_child.iter().filter(|&&x| usize::from(x) == c).count()
        }
        _ => t.row_msg.len(),
    }
}

pub(super) fn frame_of(t: &TopicData, mapping: &Mapping, role: Role) -> Frame {
    let m = match role {
        Role::Pose => &mapping.pose,
        _ => &mapping.reference,
    };
    if m.topic.as_deref() == Some(t.topic.as_str()) {
        if let Some(f) = m.velocity_frame {
            return f;
        }
        if m.velocity.is_some() {
            return Frame::World;
        }
    }
    default_spec(&t.schema)
        .map(|s| s.velocity_frame)
        .unwrap_or(Frame::World)
}
