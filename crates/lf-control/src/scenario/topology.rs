//! The tree of a scenario file: its followers in either form with the field paths their errors
//! name, and the robot index order, parents first, with every refusal of a bad tree (names,
//! unknown parents, self-loops, cycles, size). The order is described in `docs/formations.md`.

use super::file::{FOLLOWER_NAME, FollowerEntry, LEADER_NAME, MAX_ROBOTS, ScenarioFile};
use crate::error::{ScenarioError, ensure};
use std::collections::{HashMap, HashSet};

impl ScenarioFile {
    /// The followers as `[[followers]]` entries with the field paths their errors name:
    /// the two-robot form is one follower named `follower` of the leader.
    pub(crate) fn follower_entries(
        &self,
    ) -> Result<Vec<(FieldPaths, FollowerEntry)>, ScenarioError> {
        match (&self.follower, &self.formation, self.followers.is_empty()) {
            (Some(f), Some(formation), true) => Ok(vec![(
                FieldPaths::TwoRobot,
                FollowerEntry {
                    name: FOLLOWER_NAME.into(),
                    follows: LEADER_NAME.into(),
                    initial_pose: f.initial_pose,
                    gains: f.gains,
                    formation: formation.clone(),
                    min_distance: f.min_distance,
                },
            )]),
            (None, None, false) => Ok(self
                .followers
                .iter()
                .enumerate()
                .map(|(i, e)| (FieldPaths::Entry(i), e.clone()))
                .collect()),
            (None, None, true) => Err(ScenarioError::field(
                "followers",
                "no follower: give [follower] and [formation], or [[followers]]",
            )),
            (Some(_), None, true) => Err(ScenarioError::field(
                "follower",
                "the two-robot form needs [formation] too",
            )),
            (None, Some(_), true) => Err(ScenarioError::field(
                "formation",
                "the two-robot form needs [follower] too",
            )),
            _ => Err(ScenarioError::field(
                "followers",
                "give either [follower] + [formation] (two robots) or [[followers]], not both",
            )),
        }
    }
}

/// Where a follower's fields live in the file, for error messages: `[follower]` and
/// `[formation]` for the two-robot form, `[[followers]]`' entry `i` otherwise. Each path is
/// formatted only when an error names it.
#[derive(Debug, Clone, Copy)]
pub(crate) enum FieldPaths {
    TwoRobot,
    Entry(usize),
}

impl FieldPaths {
    pub(crate) fn two_robot(self) -> bool {
        matches!(self, FieldPaths::TwoRobot)
    }

    /// The path of the follower's `key` (`name`, `follows`, `initial_pose`, `gains`,
    /// `min_distance`, `formation`).
    fn of(self, key: &str) -> String {
        match (self, key) {
            (FieldPaths::TwoRobot, "name" | "follows") => "follower".into(),
            (FieldPaths::TwoRobot, "formation") => "formation".into(),
            (FieldPaths::TwoRobot, _) => format!("follower.{key}"),
            (FieldPaths::Entry(i), _) => format!("followers[{i}].{key}"),
        }
    }

    pub(crate) fn name(self) -> String {
        self.of("name")
    }

    pub(crate) fn follows(self) -> String {
        self.of("follows")
    }

    pub(crate) fn initial_pose(self) -> String {
        self.of("initial_pose")
    }

    pub(crate) fn gains(self) -> String {
        self.of("gains")
    }

    pub(crate) fn min_distance(self) -> String {
        self.of("min_distance")
    }

    pub(crate) fn formation(self) -> String {
        self.of("formation")
    }
}

/// Whether a name can stand in a CSV field, an MCAP topic and a Foxglove frame id as it is.
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// The followers' file indices in robot index order (docs/formations.md): repeatedly the
/// first follower in file order whose parent already has an index. Refuses bad, reserved and
/// duplicate names, unknown parents, self-loops, cycles (named) and more than [`MAX_ROBOTS`].
pub(crate) fn robot_order(
    entries: &[(FieldPaths, FollowerEntry)],
) -> Result<Vec<usize>, ScenarioError> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    if entries.len() + 1 > MAX_ROBOTS {
        return Err(ScenarioError::field(
            "followers",
            format!(
                "{} robots, more than this program supports ({MAX_ROBOTS}, the leader included)",
                entries.len() + 1
            ),
        ));
    }
    let by_name = names(entries)?;
    let children = children(entries, &by_name)?;
    // A heap of the followers whose parent is placed: the first in file order goes next.
    let mut ready: BinaryHeap<Reverse<usize>> = children
        .get(&None)
        .map(|c| c.iter().map(|&i| Reverse(i)).collect())
        .unwrap_or_default();
    let mut order = Vec::with_capacity(entries.len());
    while let Some(Reverse(i)) = ready.pop() {
        order.push(i);
        if let Some(c) = children.get(&Some(i)) {
            ready.extend(c.iter().map(|&j| Reverse(j)));
        }
    }
    if order.len() < entries.len() {
        return Err(cycle(entries, &by_name, &order));
    }
    Ok(order)
}

/// Each follower's file index by name; refuses bad, reserved and duplicate names.
fn names(entries: &[(FieldPaths, FollowerEntry)]) -> Result<HashMap<&str, usize>, ScenarioError> {
    let mut by_name: HashMap<&str, usize> = HashMap::with_capacity(entries.len());
    for (i, (paths, e)) in entries.iter().enumerate() {
        ensure(plain_name(&e.name), || {
            ScenarioError::field(
                &paths.name(),
                format!(
                    "'{}': a name is letters, digits, '_' and '-' (it names CSV rows, MCAP topics and frames)",
                    e.name
                ),
            )
        })?;
        ensure(e.name != LEADER_NAME, || {
            ScenarioError::field(
                &paths.name(),
                format!("'{LEADER_NAME}' is reserved for robot 0"),
            )
        })?;
        if let Some(first) = by_name.insert(&e.name, i) {
            return Err(ScenarioError::field(
                &paths.name(),
                format!("duplicate name '{}' (also followers[{first}])", e.name),
            ));
        }
    }
    Ok(by_name)
}

/// The children of each parent in file order, the leader's under `None`; refuses self-loops
/// and unknown parents.
fn children(
    entries: &[(FieldPaths, FollowerEntry)],
    by_name: &HashMap<&str, usize>,
) -> Result<HashMap<Option<usize>, Vec<usize>>, ScenarioError> {
    let mut children: HashMap<Option<usize>, Vec<usize>> = HashMap::new();
    for (i, (paths, e)) in entries.iter().enumerate() {
        ensure(e.follows != e.name, || {
            ScenarioError::field(&paths.follows(), format!("'{}' follows itself", e.name))
        })?;
        let parent = if e.follows == LEADER_NAME {
            None
        } else {
            match by_name.get(e.follows.as_str()) {
                Some(&p) => Some(p),
                None => {
                    return Err(ScenarioError::field(
                        &paths.follows(),
                        format!(
                            "unknown robot '{}' (neither '{LEADER_NAME}' nor a follower's name)",
                            e.follows
                        ),
                    ));
                }
            }
        };
        children.entry(parent).or_default().push(i);
    }
    Ok(children)
}

/// The error for followers that never reach the leader: from the first of them, walk up the
/// parents until a name repeats, and name that cycle at the `follows` of its first member in
/// file order.
fn cycle(
    entries: &[(FieldPaths, FollowerEntry)],
    by_name: &HashMap<&str, usize>,
    placed: &[usize],
) -> ScenarioError {
    let placed: HashSet<usize> = placed.iter().copied().collect();
    let start = (0..entries.len())
        .find(|i| !placed.contains(i))
        .unwrap_or(0);
    let mut seen = vec![start];
    let mut at = start;
    loop {
        let next = entries
            .get(at)
            .and_then(|(_, e)| by_name.get(e.follows.as_str()))
            .copied()
            .unwrap_or(start);
        if let Some(pos) = seen.iter().position(|&s| s == next) {
            let members = seen.get(pos..).unwrap_or_default();
            let cycle: Vec<&str> = members
                .iter()
                .chain(std::iter::once(&next))
                .filter_map(|&j| entries.get(j).map(|(_, e)| e.name.as_str()))
                .collect();
            let first = members.iter().min().copied().unwrap_or(start);
            let path = entries
                .get(first)
                .map_or_else(|| "followers".to_string(), |(p, _)| p.follows());
            return ScenarioError::field(
                &path,
                format!(
                    "a cycle: {} (each follows the next; none leads to '{LEADER_NAME}')",
                    cycle.join(" -> ")
                ),
            );
        }
        seen.push(next);
        at = next;
    }
}
