//! The walk down a formation tree level by level, `L::WIDTH` followers at a time: the robots of
//! one depth are independent given their parents (a follower's reference and feed-forward read
//! only its parent's measured pose and command), so a level's edges run the geometry, eq. (2),
//! the reference, the law, eq. (6)-(7), and the saturation, eq. (14), in SIMD lanes
//! ([`crate::lanes`]) once the level above is done. The order of the levels comes from a
//! counting sort of the depths in the caller's room each sample (about 35 instructions a
//! robot), so no order computed for another tree can be applied to this one.
//!
//! Every lane runs the scalar path's operations in its order with no fused multiply-add
//! ([`Geometry::with_trig`](crate::Geometry::with_trig),
//! [`Follower::step_trig`](crate::Follower::step_trig) and [`Drive::apply`]), so the commands
//! and edge states are the walk's bits. What lanes cannot decide the scalar path does: wherever
//! any lane would be refused (poses too close or not finite, a twist or wheel speed not
//! finite, a saturation beyond 1e30 times the limit) or an angle difference lies beyond the
//! wrap's one-shift range (3π), [`walk_levels`] gives up and the caller walks the whole sample
//! robot after robot, which names the refusal as it always has.

use crate::angle::{pi, shift, two_pi};
use crate::batch::{GeometryLanes, PoseLanes, geometry_lanes};
use crate::error::Error;
use crate::follower::Follower;
use crate::lanes::{Lanes, all_finite};
use crate::mecanum::{Drive, Saturated};
use crate::reference::Reference;
use crate::tree::{
    EdgeState, FormationTree, ParentTwist, SampleInput, leader_command, twist_estimate,
};
use crate::types::{Pose, Relative, Twist};

/// The widest lanes the level walk gathers into (its stack arrays' length).
const MAX_WIDTH: usize = 4;

/// Entries of scratch a level walk of `robots` robots needs (each robot's depth, where each
/// depth's run ends, the followers in depth order).
pub const fn level_room(robots: usize) -> usize {
    3 * robots
}

/// [`FormationTree::step_lanes`]'s sample level by level over the heading trigs computed
/// before, or `None` (the outputs then partly written) where the caller must
/// walk it robot after robot: a refusal anywhere, an angle beyond the wraps' range, room of
/// the wrong size. `shape` is called once for each robot whose law's twist lanes computed, in
/// level order (the leader first).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn walk_levels<L: Lanes>(
    tree: &FormationTree<'_, f64>,
    input: &SampleInput<'_, f64>,
    trig: &[(f64, f64)],
    levels: &mut [u32],
    commands: &mut [Saturated<f64>],
    states: &mut [EdgeState<f64>],
    shape: &impl Fn(usize, &Pose<f64>, (f64, f64), Twist<f64>) -> Result<Twist<f64>, Error>,
) -> Option<()> {
    let n = tree.robots();
    let sizes_fit = L::WIDTH <= MAX_WIDTH
        && u32::try_from(n).is_ok()
        && input.measured.len() == n
        && trig.len() == n
        && commands.len() == n
        && states.len() == n - 1
        && levels.len() == level_room(n)
        && input.t.is_finite();
    if !sizes_fit {
        return None;
    }
    if let ParentTwist::Estimated {
        previous,
        period_secs,
    } = input.parent_twist
    {
        let previous_fits = previous.is_none_or(|p| p.len() == n);
        if !(period_secs.is_finite() && period_secs > 0.0 && previous_fits) {
            return None;
        }
    }
    // The leader, as the walk computes it.
    let (leader_pose, leader_trig) = (input.measured.first()?, *trig.first()?);
    let u0 = leader_command(input, leader_pose, leader_trig, shape).ok()?;
    *commands.first_mut()? = u0;
    let (order, ends) = depth_order(tree, levels)?;
    let mut begin = 0;
    for &end in ends {
        let level = order.get(begin as usize..end as usize)?;
        for chunk in level.chunks(L::WIDTH) {
            edges_in_lanes::<L>(tree, input, trig, chunk, commands, states, shape)?;
        }
        begin = end;
    }
    Some(())
}

/// The followers sorted by depth, stable by index (a counting sort in `room`), and where each
/// depth's run ends: depth `d ≥ 1` is `order[ends[d − 2] .. ends[d − 1]]` (from 0 for
/// `d = 1`). `None` for room of the wrong size.
fn depth_order<'r>(
    tree: &FormationTree<'_, f64>,
    room: &'r mut [u32],
) -> Option<(&'r [u32], &'r [u32])> {
    let n = tree.robots();
    let (depth, rest) = room.split_at_mut_checked(n)?;
    let (ends, order) = rest.split_at_mut_checked(n)?;
    *depth.first_mut()? = 0;
    let mut deepest = 0;
    for (i, edge) in tree.edges().iter().enumerate() {
        let d = depth.get(edge.parent())? + 1;
        *depth.get_mut(i + 1)? = d;
        deepest = deepest.max(d);
    }
    // ends[d − 1] counts depth d's followers, then (summed) holds where its run begins, then
    // (each placement moving it on) where it ends.
    let ends = ends.get_mut(..deepest as usize)?;
    ends.fill(0);
    for &d in depth.iter().skip(1) {
        *ends.get_mut(d as usize - 1)? += 1;
    }
    let mut sum = 0;
    for e in ends.iter_mut() {
        let count = *e;
        *e = sum;
        sum += count;
    }
    for (i, &d) in depth.iter().enumerate().skip(1) {
        let at = ends.get_mut(d as usize - 1)?;
        *order.get_mut(*at as usize)? = i as u32;
        *at += 1;
    }
    Some((order, ends))
}

/// One chunk of a level's followers (at most `L::WIDTH`, none of them another's parent):
/// the walk's edge for each, in lanes.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn edges_in_lanes<L: Lanes>(
    tree: &FormationTree<'_, f64>,
    input: &SampleInput<'_, f64>,
    trig: &[(f64, f64)],
    chunk: &[u32],
    commands: &mut [Saturated<f64>],
    states: &mut [EdgeState<f64>],
    shape: &impl Fn(usize, &Pose<f64>, (f64, f64), Twist<f64>) -> Result<Twist<f64>, Error>,
) -> Option<()> {
    // Each lane's inputs, looked up robot by robot (each index checked once); lanes past the
    // chunk repeat its first robot (computed, not written).
    let first = lane_input(tree, input, trig, commands, *chunk.first()? as usize)?;
    let mut lanes = [first; MAX_WIDTH];
    // Slices, not `zip(..).skip(1)`: `Skip` over a `Zip` steps by a call that is not inlined.
    let (others, robots) = (lanes.get_mut(1..L::WIDTH)?, chunk.get(1..)?);
    for (slot, &r) in others.iter_mut().zip(robots) {
        *slot = lane_input(tree, input, trig, commands, r as usize)?;
    }
    let u: [L; 3] = [
        gather(&lanes, |i| i.parent_twist.vx),
        gather(&lanes, |i| i.parent_twist.vy),
        gather(&lanes, |i| i.parent_twist.omega),
    ];
    let eta = [
        gather(&lanes, |i| i.reference.eta.distance),
        gather(&lanes, |i| i.reference.eta.alpha),
        gather(&lanes, |i| i.reference.eta.theta_f),
    ];
    let rate = [
        gather(&lanes, |i| i.reference.eta_rate.distance),
        gather(&lanes, |i| i.reference.eta_rate.alpha),
        gather(&lanes, |i| i.reference.eta_rate.theta_f),
    ];
    // What `Follower::step_trig` checks first.
    if !all_finite(&[
        u[0], u[1], u[2], eta[0], eta[1], eta[2], rate[0], rate[1], rate[2],
    ]) {
        return None;
    }
    // The edges' geometry, eq. (2), as `Geometry::with_trig` computes it.
    let leader = pose_lanes(&lanes, |i| (i.parent_pose, i.parent_trig));
    let own = pose_lanes(&lanes, |i| (i.own_pose, i.own_trig));
    let min_distance = gather(&lanes, |i| i.follower.min_distance());
    let (g, kept) = geometry_lanes::<L>(&leader, &own, min_distance);
    if L::any(!kept) {
        return None;
    }
    let k = [
        gather(&lanes, |i| i.follower.gains().k_distance()),
        gather(&lanes, |i| i.follower.gains().k_alpha()),
        gather(&lanes, |i| i.follower.gains().k_theta()),
    ];
    let (twist, error) = law(&g, k, [u[0], u[1]], eta, rate)?;
    if !all_finite(&twist) {
        return None;
    }
    // Each robot's shaping, as the walk calls it (the identity compiles to nothing).
    let mut shaped = [Twist::default(); MAX_WIDTH];
    for (j, (slot, i)) in shaped.iter_mut().zip(&lanes).enumerate().take(L::WIDTH) {
        let law = Twist::new(twist[0].lane(j), twist[1].lane(j), twist[2].lane(j));
        *slot = shape(i.robot, i.own_pose, *i.own_trig, law).ok()?;
    }
    let shaped: [L; 3] = [
        gather(&shaped, |u| u.vx),
        gather(&shaped, |u| u.vy),
        gather(&shaped, |u| u.omega),
    ];
    let driven = apply_lanes(input.drive, shaped)?;
    let [d, alpha, theta_f] = g.relative;
    for (j, i) in lanes.iter().enumerate().take(chunk.len()) {
        *commands.get_mut(i.robot)? = driven.lane(j);
        *states.get_mut(i.robot - 1)? = EdgeState {
            relative: Relative::new(d.lane(j), alpha.lane(j), theta_f.lane(j)),
            reference: i.reference,
            error: Relative::new(error[0].lane(j), error[1].lane(j), error[2].lane(j)),
        };
    }
    Some(())
}

/// What one lane of [`edges_in_lanes`] reads of its robot: its parent's and its own measured
/// pose and heading trig, the parent's twist, the edge's reference and law.
#[derive(Clone, Copy)]
struct LaneInput<'s> {
    robot: usize,
    parent_pose: &'s Pose<f64>,
    parent_trig: &'s (f64, f64),
    own_pose: &'s Pose<f64>,
    own_trig: &'s (f64, f64),
    parent_twist: Twist<f64>,
    reference: Reference<f64>,
    follower: &'s Follower<f64>,
}

/// Robot `r`'s [`LaneInput`]: its parent's twist as the walk feeds it forward, and the edge's
/// reference from the parent's measured heading and that twist's `ω`.
#[inline(always)]
fn lane_input<'s>(
    tree: &'s FormationTree<'_, f64>,
    input: &'s SampleInput<'_, f64>,
    trig: &'s [(f64, f64)],
    commands: &[Saturated<f64>],
    r: usize,
) -> Option<LaneInput<'s>> {
    let edge = tree.edges().get(r.checked_sub(1)?)?;
    let p = edge.parent();
    let parent_pose = input.measured.get(p)?;
    let parent_twist = match input.parent_twist {
        ParentTwist::Commanded => commands.get(p)?.twist,
        ParentTwist::Estimated {
            previous: Some(previous),
            period_secs,
        } => twist_estimate(previous.get(p)?, parent_pose, period_secs),
        ParentTwist::Estimated { previous: None, .. } => Twist::new(0.0, 0.0, 0.0),
    };
    Some(LaneInput {
        robot: r,
        parent_pose,
        parent_trig: trig.get(p)?,
        own_pose: input.measured.get(r)?,
        own_trig: trig.get(r)?,
        parent_twist,
        reference: edge
            .formation()
            .reference(input.t, parent_pose.theta, parent_twist.omega),
        follower: edge.follower(),
    })
}

/// One side of the lanes' edges (`side` gives a lane's parent or its own pose and trig).
#[inline(always)]
fn pose_lanes<'s, L: Lanes>(
    lanes: &[LaneInput<'s>; MAX_WIDTH],
    side: impl Fn(&LaneInput<'s>) -> (&'s Pose<f64>, &'s (f64, f64)),
) -> PoseLanes<L> {
    PoseLanes {
        x: gather(lanes, |i| side(i).0.x),
        y: gather(lanes, |i| side(i).0.y),
        theta: gather(lanes, |i| side(i).0.theta),
        sin: gather(lanes, |i| side(i).1.0),
        cos: gather(lanes, |i| side(i).1.1),
    }
}

/// The lanes whose lane `j` is `f(items[j])`.
#[inline(always)]
fn gather<L: Lanes, U>(items: &[U; MAX_WIDTH], f: impl Fn(&U) -> f64) -> L {
    L::from_fn(
        #[inline(always)]
        |j| items.get(j).map_or(0.0, &f),
    )
}

/// The follower law, eq. (6)-(7), lane by lane: `Follower::law`'s operations in its order
/// (the error `e = η − η*` with both angles wrapped, `p_d = η̇* − K e`, `B⁻¹ (A u_L − p_d)`).
/// The twist and the error, or `None` where an angle difference lies beyond 3π.
#[inline(always)]
fn law<L: Lanes>(
    g: &GeometryLanes<L>,
    [k_distance, k_alpha, k_theta]: [L; 3],
    [vx, vy]: [L; 2],
    eta: [L; 3],
    rate: [L; 3],
) -> Option<([L; 3], [L; 3])> {
    let [d, alpha, theta_f] = g.relative;
    let error = [
        d - eta[0],
        wrap_within_3pi(alpha - eta[1])?,
        wrap_within_3pi(theta_f - eta[2])?,
    ];
    let p_d = [
        rate[0] - k_distance * error[0],
        rate[1] - k_alpha * error[1],
        rate[2] - k_theta * error[2],
    ];
    // Geometry::a_times, then v = A u_L − p_d.
    let (c, s) = (g.cos_gamma, g.sin_gamma);
    let a_u = [c * vx - s * vy, -(s * vx + c * vy) * g.inverse_distance];
    let v = [a_u[0] - p_d[0], a_u[1] - p_d[1], -p_d[2]];
    // Geometry::b_inverse_times.
    let (c, s) = (g.cos_alpha, g.sin_alpha);
    let w = d * (v[2] - v[1]);
    let twist = [c * v[0] + s * w, c * w - s * v[0], -v[2]];
    Some((twist, error))
}

/// [`crate::wrap_angle`] of each lane, for angles within 3π (its two conditional shifts), or
/// `None` where any lane lies beyond (its general branch, left to the scalar path). A NaN
/// lane stays NaN, and the finite checks after the law refuse it.
#[inline(always)]
fn wrap_within_3pi<L: Lanes>(angle: L) -> Option<L> {
    let (pi, two_pi) = (pi::<f64>(), two_pi::<f64>());
    if L::any(L::splat(pi + two_pi).lt(angle.abs())) {
        return None;
    }
    let (pi, two_pi) = (L::splat(pi), L::splat(two_pi));
    Some(shift(shift(angle, pi, two_pi), pi, two_pi))
}

/// `L::WIDTH` commands as [`apply_lanes`] drives them.
struct SaturatedLanes<L: Lanes> {
    twist: [L; 3],
    wheels: [L; 4],
    scale: L,
    acted: L::Mask,
}

impl<L: Lanes> SaturatedLanes<L> {
    /// Lane `j`'s command.
    #[inline(always)]
    fn lane(&self, j: usize) -> Saturated<f64> {
        let ([vx, vy, omega], [w0, w1, w2, w3]) = (self.twist, self.wheels);
        Saturated {
            twist: Twist::new(vx.lane(j), vy.lane(j), omega.lane(j)),
            wheels: [w0.lane(j), w1.lane(j), w2.lane(j), w3.lane(j)],
            scale: self.scale.lane(j),
            acted: L::mask_lane(self.acted, j),
        }
    }
}

/// [`Drive::apply`] of each lane's twist: the wheel speeds of eq. (14) and, with a limit, the
/// whole twist scaled so that no wheel exceeds it (`Mecanum::saturate`'s operations in its
/// order). `None` where any lane's would be refused.
#[inline(always)]
fn apply_lanes<L: Lanes>(drive: &Drive<f64>, twist: [L; 3]) -> Option<SaturatedLanes<L>> {
    let wheels = drive.base().wheel_speeds_lanes(twist);
    if !all_finite(&twist) || !all_finite(&wheels) {
        return None;
    }
    let s = L::splat;
    let Some(limit) = drive.limit() else {
        return Some(SaturatedLanes {
            twist,
            wheels,
            scale: s(1.0),
            acted: s(0.0).lt(s(0.0)),
        });
    };
    // What saturate refuses of the limit itself.
    if !(limit.is_finite() && limit >= 1e-9) {
        return None;
    }
    // The largest |wheel speed| from 0, as `f64::max` folds it (no NaN here). Loops and
    // arrays written out, not `fold` and `map`: those are compiled without the caller's target
    // features, and each AVX operation in them would become a call.
    let mut peak = s(0.0);
    for &w in &wheels {
        let a = w.abs();
        peak = L::select(peak.lt(a), a, peak);
    }
    if L::any(s(limit * 1e30).lt(peak)) {
        return None;
    }
    let acted = s(limit).lt(peak);
    let scale = L::select(acted, s(limit) / peak, s(1.0));
    let ([vx, vy, omega], [w0, w1, w2, w3]) = (twist, wheels);
    let sel = L::select;
    Some(SaturatedLanes {
        twist: [
            sel(acted, vx * scale, vx),
            sel(acted, vy * scale, vy),
            sel(acted, omega * scale, omega),
        ],
        wheels: [
            sel(acted, w0 * scale, w0),
            sel(acted, w1 * scale, w1),
            sel(acted, w2 * scale, w2),
            sel(acted, w3 * scale, w3),
        ],
        scale,
        acted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::follower::{Follower, Gains};
    use crate::lanes::F64x4;
    use crate::mecanum::{AX12W_NO_LOAD_SPEED, Mecanum};
    use crate::reference::Formation;
    use crate::tree::Edge;
    use proptest::prelude::*;
    use std::format;
    use std::vec::Vec;

    /// Four twists, some near the limit (the saturation's edge), some of raw bits.
    fn twists() -> impl Strategy<Value = Vec<[f64; 3]>> {
        let near_limit = (-1.0..1.0_f64, -1.0..1.0_f64, -1.0..1.0_f64, 0.98..1.02_f64).prop_map(
            |(vx, vy, omega, k)| {
                let w = Mecanum::<f64>::paper().wheel_speeds(&Twist::new(vx, vy, omega));
                let peak = w.iter().fold(0.0_f64, |m, w| m.max(w.abs())).max(1e-12);
                let f = k * AX12W_NO_LOAD_SPEED / peak;
                [vx * f, vy * f, omega * f]
            },
        );
        let twist = prop_oneof![
            4 => near_limit,
            2 => [-1.0..1.0_f64, -1.0..1.0_f64, -3.0..3.0_f64],
            1 => [any::<u64>(), any::<u64>(), any::<u64>()].prop_map(|b| b.map(f64::from_bits)),
            1 => [-1e300..1e300_f64, -1e300..1e300_f64, -1e300..1e300_f64],
        ];
        proptest::collection::vec(twist, 4)
    }

    fn lanes<L: Lanes>(values: &[[f64; 3]], k: usize) -> L {
        L::from_fn(|j| values.get(j).map_or(0.0, |v| v[k]))
    }

    /// `apply_lanes` over `L` against `Drive::apply`, twist after twist: where every twist of a
    /// chunk is driven, the same bits; where any is refused, `None`.
    fn apply_agrees<L: Lanes>(
        drive: &Drive<f64>,
        twists: &[[f64; 3]],
    ) -> Result<(), TestCaseError> {
        for chunk in twists.chunks(L::WIDTH) {
            let want: Result<Vec<_>, _> = chunk
                .iter()
                .map(|&[vx, vy, omega]| drive.apply(&Twist::new(vx, vy, omega)))
                .collect();
            let got = apply_lanes(drive, [0, 1, 2].map(|k| lanes::<L>(chunk, k)));
            match (want, got) {
                (Ok(want), Some(got)) => {
                    let got: Vec<_> = (0..chunk.len()).map(|j| got.lane(j)).collect();
                    prop_assert_eq!(format!("{got:?}"), format!("{want:?}"));
                }
                (Err(_), None) => {}
                (want, got) => prop_assert!(false, "{want:?} but lanes {}", got.is_some()),
            }
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]

        #[test]
        fn saturation_in_lanes_is_applys_bits(twists in twists(), limited in any::<bool>()) {
            let limit = limited.then_some(AX12W_NO_LOAD_SPEED);
            let drive = Drive::new(Mecanum::paper(), limit).unwrap();
            apply_agrees::<f64>(&drive, &twists)?;
            apply_agrees::<F64x4>(&drive, &twists)?;
        }

        #[test]
        fn the_wrap_in_lanes_is_wrap_angles_bits(
            angles in proptest::collection::vec(
                prop_oneof![
                    4 => -9.5..9.5_f64,
                    1 => prop_oneof![
                        Just(core::f64::consts::PI),
                        Just(-core::f64::consts::PI),
                        Just(3.0 * core::f64::consts::PI),
                        Just(-3.0 * core::f64::consts::PI),
                        Just(f64::NAN),
                        Just(-0.0),
                    ],
                ],
                4,
            ),
        ) {
            let three_pi = core::f64::consts::PI * 3.0;
            let v = F64x4::from_array([angles[0], angles[1], angles[2], angles[3]]);
            match wrap_within_3pi(v) {
                Some(w) => for (j, &a) in angles.iter().enumerate() {
                    prop_assert!(a.abs() <= three_pi || a.is_nan());
                    let want = crate::wrap_angle(a);
                    prop_assert!(w.lane(j).to_bits() == want.to_bits() || want.is_nan(), "{a}");
                },
                None => prop_assert!(angles.iter().any(|a| a.abs() > three_pi)),
            }
        }

        #[test]
        fn the_depth_order_is_every_follower_once_by_depth_then_index(
            parents in (1_usize..40).prop_flat_map(|n| {
                (1..n).map(|i| 0..i).collect::<Vec<_>>()
            }),
        ) {
            let law = Follower::new(Gains::paper(), 0.05).unwrap();
            let formation = Formation::rigid_body(0.35, 0.0).unwrap();
            let edges: Vec<_> = parents.iter().map(|&p| Edge::new(p, law, formation)).collect();
            let tree = FormationTree::new(&edges).unwrap();
            let n = tree.robots();
            let mut depth = std::vec![0_u32; n];
            for (i, &p) in parents.iter().enumerate() {
                depth[i + 1] = depth[p] + 1;
            }
            let mut want: Vec<u32> = (1..n as u32).collect();
            want.sort_by_key(|&r| (depth[r as usize], r));
            let mut room = std::vec![0; level_room(n)];
            let (order, ends) = depth_order(&tree, &mut room).unwrap();
            prop_assert_eq!(&order[..n - 1], &want[..]);
            // Depth d's run ends after the last follower of depth ≤ d.
            for (d, &end) in ends.iter().enumerate() {
                let within = depth.iter().skip(1).filter(|&&e| e <= d as u32 + 1).count();
                prop_assert_eq!(end as usize, within);
            }
            prop_assert_eq!(ends.len() as u32, depth.iter().copied().max().unwrap_or(0));
        }
    }
}
