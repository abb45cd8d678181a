//! Max-flow / min-cut by Boykov and Kolmogorov ("An Experimental Comparison of
//! Min-Cut/Max-Flow Algorithms for Energy Minimization in Vision", TPAMI 2004): two
//! search trees, one from the source and one from the sink, grown until they touch,
//! the path augmented, orphans re-adopted; with the timestamp and distance heuristic of
//! Kolmogorov's `maxflow` library so adoption walks short paths. Built for the graphs
//! vision gives (each node has a few neighbours and terminal links), where it is much
//! faster than augmenting along shortest paths.
//!
//! Capacities are `f64`; the bottleneck arc of every augmentation is left at exactly zero
//! (x - x == 0 in IEEE arithmetic), which is all the algorithm needs to terminate.

use std::collections::VecDeque;

const NONE: u32 = u32::MAX;
const TERMINAL: u32 = u32::MAX - 1;
const ORPHAN: u32 = u32::MAX - 2;

/// A graph of `n` nodes between a source and a sink, solved once by [`MaxFlow::solve`].
#[derive(Clone, Debug, Default)]
pub struct MaxFlow {
    /// First outgoing arc per node (NONE when it has none).
    first: Vec<u32>,
    /// Residual capacity from the source (> 0) or to the sink (< 0).
    tr_cap: Vec<f64>,
    /// Per arc: the node it points to, the next arc of its tail, the residual capacity.
    /// Arcs come in pairs: `a ^ 1` is `a`'s reverse.
    head: Vec<u32>,
    next: Vec<u32>,
    cap: Vec<f64>,
    /// Flow already counted when terminal links of one node were netted.
    flow: f64,
    /// After `solve`: whether each node lies on the source side of the minimum cut.
    source_side: Vec<bool>,
}

impl MaxFlow {
    /// A graph of `nodes` nodes, room for `arcs_hint` edges.
    pub fn new(nodes: usize, edges_hint: usize) -> MaxFlow {
        MaxFlow {
            first: vec![NONE; nodes],
            tr_cap: vec![0.0; nodes],
            head: Vec::with_capacity(2 * edges_hint),
            next: Vec::with_capacity(2 * edges_hint),
            cap: Vec::with_capacity(2 * edges_hint),
            flow: 0.0,
            source_side: Vec::new(),
        }
    }

    pub fn nodes(&self) -> usize {
        self.first.len()
    }

    /// An edge i -> j of capacity `cap` and j -> i of capacity `rev` (negative values
    /// count as zero).
    pub fn add_edge(&mut self, i: usize, j: usize, cap: f64, rev: f64) {
        debug_assert!(i != j && i < self.nodes() && j < self.nodes());
        let a = self.head.len() as u32;
        self.head.push(j as u32);
        self.next.push(self.first[i]);
        self.cap.push(cap.max(0.0));
        self.first[i] = a;
        self.head.push(i as u32);
        self.next.push(self.first[j]);
        self.cap.push(rev.max(0.0));
        self.first[j] = a + 1;
    }

    /// Links of node `i` from the source (`source`) and to the sink (`sink`); only their
    /// difference needs an arc, the smaller part is flow already.
    pub fn add_terminal(&mut self, i: usize, source: f64, sink: f64) {
        let (source, sink) = (source.max(0.0), sink.max(0.0));
        self.tr_cap[i] += source - sink;
        self.flow += source.min(sink);
    }

    /// Whether node `i` is on the source side of the minimum cut (after `solve`).
    pub fn is_source_side(&self, i: usize) -> bool {
        self.source_side.get(i).copied().unwrap_or(false)
    }

    /// Computes the maximum flow (returned) and the minimum cut.
    pub fn solve(&mut self) -> f64 {
        let n = self.nodes();
        let mut s = Search {
            parent: vec![NONE; n],
            sink_tree: vec![false; n],
            ts: vec![0; n],
            dist: vec![0; n],
            active: vec![false; n],
            queue: VecDeque::new(),
            orphans: VecDeque::new(),
            time: 0,
        };
        for i in 0..n {
            if self.tr_cap[i] != 0.0 {
                s.sink_tree[i] = self.tr_cap[i] < 0.0;
                s.parent[i] = TERMINAL;
                s.dist[i] = 1;
                s.activate(i as u32);
            }
        }
        let mut current: Option<u32> = None;
        loop {
            let i = match current.take().filter(|&i| s.parent[i as usize] != NONE) {
                Some(i) => i,
                None => match s.next_active() {
                    Some(i) => i,
                    None => break,
                },
            };
            let iu = i as usize;
            // Growth: the first arc that reaches the other tree, from source side to sink side.
            let mut meet = NONE;
            let mut a = self.first[iu];
            while a != NONE {
                let au = a as usize;
                let residual = if s.sink_tree[iu] {
                    self.cap[au ^ 1]
                } else {
                    self.cap[au]
                };
                if residual > 0.0 {
                    let j = self.head[au] as usize;
                    if s.parent[j] == NONE {
                        s.sink_tree[j] = s.sink_tree[iu];
                        s.parent[j] = a ^ 1;
                        s.ts[j] = s.ts[iu];
                        s.dist[j] = s.dist[iu] + 1;
                        s.activate(j as u32);
                    } else if s.sink_tree[j] != s.sink_tree[iu] {
                        meet = if s.sink_tree[iu] { a ^ 1 } else { a };
                        break;
                    } else if s.ts[j] <= s.ts[iu] && s.dist[j] > s.dist[iu] {
                        s.parent[j] = a ^ 1;
                        s.ts[j] = s.ts[iu];
                        s.dist[j] = s.dist[iu] + 1;
                    }
                }
                a = self.next[au];
            }
            s.time += 1;
            if meet != NONE {
                // Grow from this node again once the path is gone: it may touch more.
                current = Some(i);
                self.augment(meet, &mut s);
                while let Some(o) = s.orphans.pop_front() {
                    if s.sink_tree[o as usize] {
                        self.adopt(o as usize, true, &mut s);
                    } else {
                        self.adopt(o as usize, false, &mut s);
                    }
                }
            }
        }
        self.source_side = (0..n)
            .map(|i| s.parent[i] != NONE && !s.sink_tree[i])
            .collect();
        self.flow
    }

    /// Pushes the bottleneck along source -> ... -> tail(m) -m-> head(m) -> ... -> sink.
    fn augment(&mut self, m: u32, s: &mut Search) {
        let mu = m as usize;
        let mut bottleneck = self.cap[mu];
        // Source side.
        let mut i = self.head[mu ^ 1] as usize;
        loop {
            let a = s.parent[i];
            if a == TERMINAL {
                bottleneck = bottleneck.min(self.tr_cap[i]);
                break;
            }
            bottleneck = bottleneck.min(self.cap[a as usize ^ 1]);
            i = self.head[a as usize] as usize;
        }
        // Sink side.
        let mut i = self.head[mu] as usize;
        loop {
            let a = s.parent[i];
            if a == TERMINAL {
                bottleneck = bottleneck.min(-self.tr_cap[i]);
                break;
            }
            bottleneck = bottleneck.min(self.cap[a as usize]);
            i = self.head[a as usize] as usize;
        }
        self.cap[mu ^ 1] += bottleneck;
        self.cap[mu] -= bottleneck;
        let mut i = self.head[mu ^ 1] as usize;
        loop {
            let a = s.parent[i];
            if a == TERMINAL {
                self.tr_cap[i] -= bottleneck;
                if self.tr_cap[i] == 0.0 {
                    s.make_orphan(i);
                }
                break;
            }
            let au = a as usize;
            self.cap[au] += bottleneck;
            self.cap[au ^ 1] -= bottleneck;
            if self.cap[au ^ 1] == 0.0 {
                s.make_orphan(i);
            }
            i = self.head[au] as usize;
        }
        let mut i = self.head[mu] as usize;
        loop {
            let a = s.parent[i];
            if a == TERMINAL {
                self.tr_cap[i] += bottleneck;
                if self.tr_cap[i] == 0.0 {
                    s.make_orphan(i);
                }
                break;
            }
            let au = a as usize;
            self.cap[au ^ 1] += bottleneck;
            self.cap[au] -= bottleneck;
            if self.cap[au] == 0.0 {
                s.make_orphan(i);
            }
            i = self.head[au] as usize;
        }
        self.flow += bottleneck;
    }

    /// Finds orphan `i` a new parent in its own tree (the nearest to the terminal by the
    /// distance marks), or frees it and orphans its children.
    fn adopt(&mut self, i: usize, sink: bool, s: &mut Search) {
        let mut best = NONE;
        let mut best_d = u32::MAX;
        let mut a0 = self.first[i];
        while a0 != NONE {
            let a0u = a0 as usize;
            // The arc from the candidate parent towards the terminal side must have room.
            let residual = if sink {
                self.cap[a0u]
            } else {
                self.cap[a0u ^ 1]
            };
            let j0 = self.head[a0u] as usize;
            if residual > 0.0 && s.sink_tree[j0] == sink && s.parent[j0] != NONE {
                // Does j0 still reach the terminal? Count the steps.
                let mut d = 0u32;
                let mut j = j0;
                let reaches = loop {
                    if s.ts[j] == s.time {
                        d += s.dist[j];
                        break true;
                    }
                    let a = s.parent[j];
                    d += 1;
                    if a == TERMINAL {
                        s.ts[j] = s.time;
                        s.dist[j] = 1;
                        break true;
                    }
                    if a == ORPHAN {
                        break false;
                    }
                    j = self.head[a as usize] as usize;
                };
                if reaches {
                    if d < best_d {
                        best = a0;
                        best_d = d;
                    }
                    let mut j = j0;
                    while s.ts[j] != s.time {
                        s.ts[j] = s.time;
                        s.dist[j] = d;
                        d -= 1;
                        j = self.head[s.parent[j] as usize] as usize;
                    }
                }
            }
            a0 = self.next[a0u];
        }
        if best != NONE {
            s.parent[i] = best;
            s.ts[i] = s.time;
            s.dist[i] = best_d + 1;
            return;
        }
        s.parent[i] = NONE;
        let mut a0 = self.first[i];
        while a0 != NONE {
            let a0u = a0 as usize;
            let j = self.head[a0u] as usize;
            if s.sink_tree[j] == sink && s.parent[j] != NONE {
                let residual = if sink {
                    self.cap[a0u]
                } else {
                    self.cap[a0u ^ 1]
                };
                if residual > 0.0 {
                    s.activate(j as u32);
                }
                let a = s.parent[j];
                if a != TERMINAL && a != ORPHAN && self.head[a as usize] as usize == i {
                    s.parent[j] = ORPHAN;
                    s.orphans.push_back(j as u32);
                }
            }
            a0 = self.next[a0u];
        }
    }
}

/// The two trees while solving.
struct Search {
    /// Arc to the parent (its head is the parent), TERMINAL, ORPHAN, or NONE (free).
    parent: Vec<u32>,
    sink_tree: Vec<bool>,
    ts: Vec<u32>,
    dist: Vec<u32>,
    active: Vec<bool>,
    queue: VecDeque<u32>,
    orphans: VecDeque<u32>,
    time: u32,
}

impl Search {
    fn activate(&mut self, i: u32) {
        if !self.active[i as usize] {
            self.active[i as usize] = true;
            self.queue.push_back(i);
        }
    }

    fn next_active(&mut self) -> Option<u32> {
        while let Some(i) = self.queue.pop_front() {
            self.active[i as usize] = false;
            if self.parent[i as usize] != NONE {
                return Some(i);
            }
        }
        None
    }

    fn make_orphan(&mut self, i: usize) {
        self.parent[i] = ORPHAN;
        self.orphans.push_front(i as u32);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use std::collections::HashMap;

    /// Random graphs (sparse and dense, with terminal links on some nodes) against
    /// pathfinding's Edmonds-Karp: the same maximum flow, and our cut's capacity equals it.
    #[test]
    fn max_flow_equals_edmonds_karp_on_random_graphs() {
        let mut rng = Rng::new(23);
        for round in 0..300 {
            let n = 2 + (rng.next_u64() % 40) as usize;
            let density = [0.05, 0.2, 0.6][round % 3];
            let mut g = MaxFlow::new(n, n * 4);
            // Reference graph: nodes 0..n, source n, sink n + 1; capacities summed per arc.
            let mut caps: HashMap<(usize, usize), i64> = HashMap::new();
            let mut arcs: Vec<(usize, usize, i64)> = Vec::new();
            for i in 0..n {
                for j in 0..n {
                    if i < j && rng.f64() < density {
                        let c = (rng.next_u64() % 20) as i64;
                        let r = (rng.next_u64() % 20) as i64;
                        g.add_edge(i, j, c as f64, r as f64);
                        *caps.entry((i, j)).or_default() += c;
                        *caps.entry((j, i)).or_default() += r;
                        arcs.push((i, j, c));
                        arcs.push((j, i, r));
                    }
                }
                if rng.f64() < 0.4 {
                    let s = (rng.next_u64() % 30) as i64;
                    let t = (rng.next_u64() % 30) as i64;
                    g.add_terminal(i, s as f64, t as f64);
                    *caps.entry((n, i)).or_default() += s;
                    *caps.entry((i, n + 1)).or_default() += t;
                }
            }
            let flow = g.solve();
            let vertices: Vec<usize> = (0..n + 2).collect();
            let (_, want, _) = pathfinding::directed::edmonds_karp::edmonds_karp_dense(
                &vertices,
                &n,
                &(n + 1),
                caps.iter().map(|(&k, &c)| (k, c)),
            );
            assert_eq!(flow, want as f64, "round {round}: {n} nodes");
            // The cut our labelling gives has exactly that capacity.
            let side = |v: usize| v == n || (v < n && g.is_source_side(v));
            let cut: i64 = caps
                .iter()
                .filter(|((a, b), _)| side(*a) && !side(*b))
                .map(|(_, c)| c)
                .sum();
            assert_eq!(cut, want, "round {round}: cut capacity");
        }
    }

    #[test]
    fn a_chain_is_cut_at_its_weakest_link() {
        let mut g = MaxFlow::new(4, 3);
        g.add_terminal(0, 10.0, 0.0);
        g.add_terminal(3, 0.0, 10.0);
        g.add_edge(0, 1, 5.0, 5.0);
        g.add_edge(1, 2, 1.5, 1.5);
        g.add_edge(2, 3, 5.0, 5.0);
        assert_eq!(g.solve(), 1.5);
        let sides: Vec<bool> = (0..4).map(|i| g.is_source_side(i)).collect();
        assert_eq!(sides, [true, true, false, false]);
    }
}
