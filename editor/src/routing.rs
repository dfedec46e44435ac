//! Wire routes that keep clear of blocks.
//!
//! A route leaves its output pin to the right and enters its input pin from the left.
//! Between those two leads it runs on horizontal and vertical segments, never closer than
//! [`CLEARANCE`] to a block. A wire whose direct path (out, across at the midpoint, in) is
//! free takes it. Any other wire takes the shortest path with a cost per bend on the
//! orthogonal visibility grid: the lines along the blocks' cleared edges and through the
//! two leads. Where no free path exists (a pin boxed in by blocks), the direct path is
//! drawn anyway.

use egui::{pos2, Pos2, Rect};
use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// Distance a route keeps from every block.
pub const CLEARANCE: f32 = 10.0;
/// Straight run out of an output pin and into an input pin.
const LEAD: f32 = CLEARANCE + 4.0;
/// Length that one bend costs: a route takes a detour of up to this length to save one.
const BEND: f32 = 40.0;
/// The search starts with the blocks within this distance of the leads' bounding box.
const NEAR: f32 = 150.0;

/// A pin: where it is, and the block it is on.
#[derive(Clone, Copy, Debug)]
pub struct Pin {
    pub at: Pos2,
    pub block: Rect,
}

/// The route from an output pin to an input pin around `blocks` (which may include the
/// pins' own blocks): its corners, the output pin first, the input pin last.
pub fn route(output: Pin, input: Pin, blocks: &[Rect]) -> Vec<Pos2> {
    let (from, to) = (output.at, input.at);
    let walls: Vec<Rect> = blocks.iter().map(|b| b.expand(CLEARANCE)).collect();
    let start = pos2((from.x + LEAD).max(output.block.max.x + CLEARANCE), from.y);
    let end = pos2((to.x - LEAD).min(input.block.min.x - CLEARANCE), to.y);
    let direct = direct(from, to);
    let straight = direct_between(start, end, from, to);
    let inner = if free(&straight, &walls) {
        straight
    } else {
        match detour(start, end, &walls) {
            Some(path) => path,
            None => return direct,
        }
    };
    let mut path = Vec::with_capacity(inner.len() + 2);
    path.push(from);
    path.extend(inner);
    path.push(to);
    simplify(path)
}

/// The cheapest free path between the leads. The search starts with the walls near
/// them; a wall the path then crosses joins the search, until the path is free of every
/// wall. Where some of the walls leave no path, all of them leave none.
fn detour(start: Pos2, end: Pos2, walls: &[Rect]) -> Option<Vec<Pos2>> {
    let region = Rect::from_two_pos(start, end).expand(NEAR);
    let mut considered: Vec<Rect> = walls
        .iter()
        .copied()
        .filter(|w| w.intersects(region))
        .collect();
    loop {
        let path = search(start, end, &considered)?;
        let crossed: Vec<Rect> = walls
            .iter()
            .copied()
            .filter(|w| !considered.contains(w))
            .filter(|w| path.windows(2).any(|s| crosses(s[0], s[1], *w)))
            .collect();
        if crossed.is_empty() {
            return free(&path, walls).then_some(path);
        }
        considered.extend(crossed);
    }
}

/// Distance from `p` to the polyline `path`.
pub fn distance(p: Pos2, path: &[Pos2]) -> f32 {
    path.windows(2)
        .map(|s| {
            let box_ = Rect::from_two_pos(s[0], s[1]);
            (box_.clamp(p) - p).length()
        })
        .fold(f32::INFINITY, f32::min)
}

/// True if the axis-aligned segment `a`-`b` passes through the inside of `wall` (running
/// along its edge is allowed).
pub fn crosses(a: Pos2, b: Pos2, wall: Rect) -> bool {
    let s = Rect::from_two_pos(a, b);
    s.min.x < wall.max.x && s.max.x > wall.min.x && s.min.y < wall.max.y && s.max.y > wall.min.y
}

/// The path egui-snarl draws: across at the midpoint of the two pins.
fn direct(from: Pos2, to: Pos2) -> Vec<Pos2> {
    let mid = (from.x + to.x) / 2.0;
    simplify(vec![from, pos2(mid, from.y), pos2(mid, to.y), to])
}

/// The direct path between the leads (or, for a wire running backwards, an empty one
/// that no wall lets through).
fn direct_between(start: Pos2, end: Pos2, from: Pos2, to: Pos2) -> Vec<Pos2> {
    let mid = (from.x + to.x) / 2.0;
    if mid < start.x || mid > end.x {
        return Vec::new();
    }
    vec![start, pos2(mid, start.y), pos2(mid, end.y), end]
}

/// True if the path has a segment and none of its segments crosses a wall.
fn free(path: &[Pos2], walls: &[Rect]) -> bool {
    !path.is_empty()
        && path
            .windows(2)
            .all(|s| walls.iter().all(|w| !crosses(s[0], s[1], *w)))
}

/// Drops repeated points and the middle one of three collinear points.
fn simplify(path: Vec<Pos2>) -> Vec<Pos2> {
    let mut out: Vec<Pos2> = Vec::with_capacity(path.len());
    for p in path {
        if out.last() == Some(&p) {
            continue;
        }
        if let [.., a, b] = out[..] {
            if (a.x == b.x && b.x == p.x) || (a.y == b.y && b.y == p.y) {
                out.pop();
            }
        }
        out.push(p);
    }
    out
}

/// Headings on the grid.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Heading {
    East,
    West,
    South,
    North,
}

impl Heading {
    const ALL: [Heading; 4] = [Heading::East, Heading::West, Heading::South, Heading::North];

    fn index(self) -> usize {
        self as usize
    }

    fn reverse(self) -> Heading {
        match self {
            Heading::East => Heading::West,
            Heading::West => Heading::East,
            Heading::South => Heading::North,
            Heading::North => Heading::South,
        }
    }
}

/// A path cost, ordered for the heap.
#[derive(Clone, Copy, PartialEq)]
struct Cost(f32);

impl Eq for Cost {}

impl PartialOrd for Cost {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Cost {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The orthogonal visibility grid of some walls: the lines along their edges and through
/// the two leads, with the grid's edges that run through a wall marked blocked.
struct Grid {
    xs: Vec<f32>,
    ys: Vec<f32>,
    /// Edge (i, j)-(i+1, j), at `j * (xs.len() - 1) + i`.
    east_blocked: Vec<bool>,
    /// Edge (i, j)-(i, j+1), at `i * (ys.len() - 1) + j`.
    south_blocked: Vec<bool>,
}

impl Grid {
    fn new(start: Pos2, end: Pos2, walls: &[Rect]) -> Grid {
        let xs = lines(
            [start.x, end.x]
                .into_iter()
                .chain(walls.iter().flat_map(|w| [w.min.x, w.max.x])),
        );
        let ys = lines(
            [start.y, end.y]
                .into_iter()
                .chain(walls.iter().flat_map(|w| [w.min.y, w.max.y])),
        );
        let (nx, ny) = (xs.len(), ys.len());
        let mut east_blocked = vec![false; ny * nx.saturating_sub(1)];
        let mut south_blocked = vec![false; nx * ny.saturating_sub(1)];
        for w in walls {
            // Lines strictly inside the wall, and the edges between them that it covers.
            let inside = |v: &[f32], lo: f32, hi: f32| {
                v.partition_point(|&c| c <= lo)..v.partition_point(|&c| c < hi)
            };
            let covered = |v: &[f32], lo: f32, hi: f32| {
                v.partition_point(|&c| c <= lo).saturating_sub(1)..v.partition_point(|&c| c < hi)
            };
            for j in inside(&ys, w.min.y, w.max.y) {
                for i in covered(&xs, w.min.x, w.max.x) {
                    if i + 1 < nx && xs[i + 1] > w.min.x && xs[i] < w.max.x {
                        east_blocked[j * (nx - 1) + i] = true;
                    }
                }
            }
            for i in inside(&xs, w.min.x, w.max.x) {
                for j in covered(&ys, w.min.y, w.max.y) {
                    if j + 1 < ny && ys[j + 1] > w.min.y && ys[j] < w.max.y {
                        south_blocked[i * (ny - 1) + j] = true;
                    }
                }
            }
        }
        Grid {
            xs,
            ys,
            east_blocked,
            south_blocked,
        }
    }

    fn point(&self, (i, j): (usize, usize)) -> Pos2 {
        pos2(self.xs[i], self.ys[j])
    }

    fn index(&self, (i, j): (usize, usize)) -> usize {
        j * self.xs.len() + i
    }

    /// The neighbouring grid point in `heading`, if the edge to it is clear.
    fn step(&self, (i, j): (usize, usize), heading: Heading) -> Option<(usize, usize)> {
        let (nx, ny) = (self.xs.len(), self.ys.len());
        let east = |i: usize, j: usize| !self.east_blocked[j * (nx - 1) + i];
        let south = |i: usize, j: usize| !self.south_blocked[i * (ny - 1) + j];
        match heading {
            Heading::East => (i + 1 < nx && east(i, j)).then(|| (i + 1, j)),
            Heading::West => (i > 0 && east(i - 1, j)).then(|| (i - 1, j)),
            Heading::South => (j + 1 < ny && south(i, j)).then(|| (i, j + 1)),
            Heading::North => (j > 0 && south(i, j - 1)).then(|| (i, j - 1)),
        }
    }
}

/// Sorted distinct coordinates.
fn lines(values: impl Iterator<Item = f32>) -> Vec<f32> {
    let mut v: Vec<f32> = values.filter(|x| x.is_finite()).collect();
    v.sort_by(f32::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 0.5);
    v
}

/// The cheapest grid path from `start` (heading east) to `end` (arriving heading east,
/// or paying one bend), with its corners: A* with the Manhattan distance as the bound.
fn search(start: Pos2, end: Pos2, walls: &[Rect]) -> Option<Vec<Pos2>> {
    let grid = Grid::new(start, end, walls);
    let find = |v: &[f32], c: f32| v.iter().position(|x| (x - c).abs() < 0.5);
    let source = (find(&grid.xs, start.x)?, find(&grid.ys, start.y)?);
    let target = (find(&grid.xs, end.x)?, find(&grid.ys, end.y)?);
    let goal = grid.point(target);
    let bound = |p: (usize, usize)| {
        let q = grid.point(p);
        (q.x - goal.x).abs() + (q.y - goal.y).abs()
    };
    let state = |p: (usize, usize), h: Heading| grid.index(p) * 4 + h.index();
    let states = grid.xs.len() * grid.ys.len() * 4;
    let mut cost = vec![f32::INFINITY; states];
    let mut came_from: Vec<Option<((usize, usize), Heading)>> = vec![None; states];
    let mut open = BinaryHeap::new();
    cost[state(source, Heading::East)] = 0.0;
    open.push(Reverse((
        Cost(bound(source)),
        source,
        Heading::East.index(),
    )));
    let mut best: Option<(f32, Heading)> = None;
    while let Some(Reverse((Cost(f), at, h))) = open.pop() {
        if best.is_some_and(|(b, _)| f >= b) {
            break;
        }
        let heading = Heading::ALL[h];
        let c = cost[state(at, heading)];
        if f > c + bound(at) {
            continue;
        }
        if at == target {
            let total = c + if heading == Heading::East { 0.0 } else { BEND };
            if best.is_none_or(|(b, _)| total < b) {
                best = Some((total, heading));
            }
            continue;
        }
        for next_heading in Heading::ALL {
            if next_heading == heading.reverse() {
                continue;
            }
            let Some(next) = grid.step(at, next_heading) else {
                continue;
            };
            let turn = if next_heading == heading { 0.0 } else { BEND };
            let c_next = c + (grid.point(next) - grid.point(at)).length() + turn;
            let s = state(next, next_heading);
            if c_next < cost[s] {
                cost[s] = c_next;
                came_from[s] = Some((at, heading));
                open.push(Reverse((
                    Cost(c_next + bound(next)),
                    next,
                    next_heading.index(),
                )));
            }
        }
    }
    let (_, mut heading) = best?;
    let mut at = target;
    let mut path = vec![grid.point(at)];
    while let Some((prev, prev_heading)) = came_from[state(at, heading)] {
        path.push(grid.point(prev));
        (at, heading) = (prev, prev_heading);
    }
    path.reverse();
    Some(simplify(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A block of 100 x 60 with its top-left corner at (x, y).
    fn block(x: f32, y: f32) -> Rect {
        Rect::from_min_size(pos2(x, y), egui::vec2(100.0, 60.0))
    }

    /// The output pin on the right edge of `b`, `dy` below its top.
    fn output(b: Rect, dy: f32) -> Pin {
        Pin {
            at: pos2(b.max.x, b.min.y + dy),
            block: b,
        }
    }

    /// The input pin on the left edge of `b`, `dy` below its top.
    fn input(b: Rect, dy: f32) -> Pin {
        Pin {
            at: pos2(b.min.x, b.min.y + dy),
            block: b,
        }
    }

    /// The route joins the pins with horizontal and vertical segments, and between its
    /// leads keeps the clearance from every block.
    fn assert_clear(path: &[Pos2], from: Pin, to: Pin, blocks: &[Rect]) {
        assert_eq!((path[0], path[path.len() - 1]), (from.at, to.at));
        for s in path.windows(2) {
            assert!(s[0].x == s[1].x || s[0].y == s[1].y, "diagonal {s:?}");
        }
        assert!(path[1].x > from.at.x, "leaves to the right: {path:?}");
        assert!(
            path[path.len() - 2].x < to.at.x,
            "enters from the left: {path:?}"
        );
        let inner = &path[1..path.len() - 1];
        for s in inner.windows(2) {
            for b in blocks {
                let w = b.expand(CLEARANCE - 0.01);
                assert!(
                    !crosses(s[0], s[1], w),
                    "{s:?} comes within the clearance of {b:?}"
                );
            }
        }
    }

    #[test]
    fn a_free_wire_takes_the_direct_path() {
        let (a, b) = (block(0.0, 0.0), block(300.0, 100.0));
        let p = route(output(a, 30.0), input(b, 30.0), &[a, b]);
        let expected = [(100.0, 30.0), (200.0, 30.0), (200.0, 130.0), (300.0, 130.0)];
        assert_eq!(p, expected.map(|(x, y)| pos2(x, y)));
        let c = block(300.0, 0.0);
        let level = route(output(a, 30.0), input(c, 30.0), &[a, c]);
        assert_eq!(level, [pos2(100.0, 30.0), pos2(300.0, 30.0)]);
    }

    #[test]
    fn a_block_in_the_way_is_passed_on_its_nearer_side() {
        // The middle block reaches 10 below the wire's line and 50 above it.
        let blocks = [block(0.0, 0.0), block(200.0, -20.0), block(400.0, 0.0)];
        let (from, to) = (output(blocks[0], 30.0), input(blocks[2], 30.0));
        let p = route(from, to, &blocks);
        assert_clear(&p, from, to, &blocks);
        let lowest = p.iter().map(|q| q.y).fold(f32::NEG_INFINITY, f32::max);
        assert_eq!(
            lowest,
            40.0 + CLEARANCE,
            "{p:?} passes below, at the clearance"
        );
        assert_eq!(p.len(), 6, "four bends: {p:?}");
    }

    #[test]
    fn a_feedback_wire_goes_around_both_its_blocks() {
        // From the right block's output back to the left block's input.
        let blocks = [block(0.0, 0.0), block(300.0, 0.0)];
        let (from, to) = (output(blocks[1], 30.0), input(blocks[0], 30.0));
        let p = route(from, to, &blocks);
        assert_clear(&p, from, to, &blocks);
        let outside = |q: &Pos2| q.y <= -CLEARANCE || q.y >= 60.0 + CLEARANCE;
        assert!(p.iter().any(outside), "{p:?}");
        assert_eq!(p.len(), 6, "the fewest bends, four: {p:?}");
    }

    /// A column of three blocks between the wire's two blocks, `gap` apart, the middle one
    /// in line with the wire.
    fn column(gap: f32) -> ([Rect; 5], Pin, Pin) {
        let (src, dst) = (block(0.0, 0.0), block(400.0, 0.0));
        let step = 60.0 + gap;
        let col = [-step, 0.0, step].map(|y| block(200.0, y));
        let blocks = [src, col[0], col[1], col[2], dst];
        (blocks, output(src, 30.0), input(dst, 30.0))
    }

    #[test]
    fn a_wire_passes_between_blocks_where_the_gap_leaves_the_clearance() {
        let (blocks, from, to) = column(40.0);
        let p = route(from, to, &blocks);
        assert_clear(&p, from, to, &blocks);
        // The gaps are 20 wide once cleared; the route runs along one of them.
        assert!(p.iter().all(|q| (-10.0..=70.0).contains(&q.y)), "{p:?}");
    }

    #[test]
    fn a_wire_goes_round_a_column_too_tight_to_pass() {
        let (blocks, from, to) = column(15.0);
        let p = route(from, to, &blocks);
        assert_clear(&p, from, to, &blocks);
        let round = |q: &Pos2| q.y <= -75.0 - CLEARANCE || q.y >= 135.0 + CLEARANCE;
        assert!(p.iter().any(round), "{p:?}");
    }

    #[test]
    fn a_boxed_in_pin_gets_the_direct_path() {
        // Another block sits against the input pin: no free path exists.
        let blocks = [block(0.0, 0.0), block(300.0, 0.0), block(200.0, 0.0)];
        let (from, to) = (output(blocks[0], 30.0), input(blocks[1], 30.0));
        assert_eq!(route(from, to, &blocks), [from.at, to.at]);
    }

    #[test]
    fn distance_to_a_route() {
        let p = [pos2(0.0, 0.0), pos2(10.0, 0.0), pos2(10.0, 10.0)];
        assert_eq!(distance(pos2(5.0, 3.0), &p), 3.0);
        assert_eq!(distance(pos2(13.0, 5.0), &p), 3.0);
        assert_eq!(distance(pos2(13.0, 14.0), &p), 5.0);
    }
}
