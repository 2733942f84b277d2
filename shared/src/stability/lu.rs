//! Sparse LU factorisation of a simplex basis, its product-form updates, and
//! hypersparse solves with it.
//!
//! A basis `B` (columns at *positions* `0..m`, rows `0..m`) is factorised once
//! by right-looking Gaussian elimination with Markowitz pivot choice and a
//! threshold on the pivot's size in its column (singletons first: most of a
//! StableLego basis is slack and residual columns with one entry). The
//! factor is then kept up to date by a list of *updates*, applied after the
//! core in order:
//!
//! - an **eta** (a simplex pivot): `B′ = B E`, `E` the identity with column
//!   `p` replaced by `α = B⁻¹ a_q`;
//! - an **extension row** (a brick added to the model): a new row and a new
//!   position whose basic column is a unit column of the new row, so that
//!   `B′ = [[B, 0], [C, D]]` is block triangular and the new position's value
//!   follows from the old ones.
//!
//! Undoing a model change truncates the list; a refactorisation starts a new
//! *epoch* (and an undo past it refactorises the restored basis).
//!
//! Solves touch only what they must: a column's entries are pushed through
//! the factor in pivot order with a heap (Gilbert–Peierls without the depth
//! first search), so a solve whose result is local to a few bricks costs
//! nothing for the rest of a large structure.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// "No index".
pub(crate) const NONE: u32 = u32::MAX;

/// Entries below this are treated as zero in solves.
const DROP: f64 = 1e-14;

/// Relative threshold for a pivot against the largest entry of its column.
const THRESHOLD: f64 = 0.05;

/// Candidate columns examined by the Markowitz search per pivot.
const SEARCH_COLUMNS: usize = 4;

/// A sparse work vector over `0..len`: dense values, the indices that may be
/// non-zero (each once), and a marker per index.
#[derive(Debug, Clone, Default)]
pub(crate) struct SparseVec {
    pub val: Vec<f64>,
    pub idx: Vec<u32>,
    mark: Vec<bool>,
}

impl SparseVec {
    /// A zero vector of length `n`.
    #[cfg(test)]
    pub fn with_len(n: usize) -> Self {
        SparseVec {
            val: vec![0.0; n],
            idx: Vec::new(),
            mark: vec![false; n],
        }
    }

    /// Grows (or shrinks) to length `n`; the vector must be clear to shrink.
    pub fn resize(&mut self, n: usize) {
        debug_assert!(n >= self.val.len() || self.idx.is_empty());
        self.val.resize(n, 0.0);
        self.mark.resize(n, false);
    }

    /// Zeroes every entry.
    pub fn clear(&mut self) {
        for &i in &self.idx {
            self.val[i as usize] = 0.0;
            self.mark[i as usize] = false;
        }
        self.idx.clear();
    }

    /// Adds `v` to entry `i`; returns whether `i` was not listed before.
    #[inline]
    pub fn add(&mut self, i: usize, v: f64) -> bool {
        self.val[i] += v;
        if self.mark[i] {
            false
        } else {
            self.mark[i] = true;
            self.idx.push(i as u32);
            true
        }
    }

    /// Sets entry `i` to `v`; returns whether `i` was not listed before.
    #[inline]
    pub fn set(&mut self, i: usize, v: f64) -> bool {
        self.val[i] = v;
        if self.mark[i] {
            false
        } else {
            self.mark[i] = true;
            self.idx.push(i as u32);
            true
        }
    }
}

/// The basis could not be factorised: these positions found no pivot and
/// these rows were left uncovered (as many of each).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Singular {
    pub positions: Vec<u32>,
    pub rows: Vec<u32>,
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    Eta,
    Ext,
    Block,
}

/// A block pivot: the columns at `positions` replaced at once (`B′ = B E`,
/// `E` the identity with those columns replaced by `α_k = B⁻¹ a_k`).
#[derive(Debug, Clone)]
struct Block {
    positions: Vec<u32>,
    /// `A_PP⁻¹`, row-major (`A_PP` = the α's at `positions`).
    inv: Vec<f64>,
    /// The α's elsewhere: (position, k, value).
    rest: Vec<(u32, u32, f64)>,
}

/// One update after the core (entries in `upd_idx`/`upd_val[start..end]`).
#[derive(Debug, Clone, Copy)]
struct Update {
    kind: Kind,
    /// Ext: the new row.
    row: u32,
    /// Eta: the pivot position; Ext: the new position.
    pos: u32,
    /// Eta: `α_p`; Ext: the basic column's entry in the new row.
    piv: f64,
    start: u32,
    end: u32,
}

/// Where a factor stands, to truncate back to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct FactorMark {
    epoch: u64,
    updates: usize,
}

impl FactorMark {
    /// The factorisation the mark was taken in.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }
}

/// Compressed lists: entries of list `k` are `idx/val[start[k]..start[k+1]]`.
#[derive(Debug, Clone, Default)]
struct Lists {
    start: Vec<u32>,
    idx: Vec<u32>,
    val: Vec<f64>,
}

impl Lists {
    fn get(&self, k: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.start[k] as usize, self.start[k + 1] as usize);
        (&self.idx[a..b], &self.val[a..b])
    }

    /// The transpose of lists `0..n` over targets `0..m`: list `t` holds
    /// `(k, v)` for every entry `(t, v)` of list `k`.
    fn transpose(&self, n: usize, m: usize) -> Lists {
        let mut count = vec![0u32; m + 1];
        for &t in &self.idx[..self.start[n] as usize] {
            count[t as usize + 1] += 1;
        }
        for t in 0..m {
            count[t + 1] += count[t];
        }
        let total = count[m] as usize;
        let mut out = Lists {
            start: count.clone(),
            idx: vec![0; total],
            val: vec![0.0; total],
        };
        let mut next = count;
        for k in 0..n {
            let (ix, vs) = self.get(k);
            for (&t, &v) in ix.iter().zip(vs) {
                let at = next[t as usize] as usize;
                out.idx[at] = k as u32;
                out.val[at] = v;
                next[t as usize] += 1;
            }
        }
        out
    }
}

/// The factor of a basis: the core LU and the updates since.
#[derive(Debug, Clone, Default)]
pub(crate) struct Factor {
    /// Size of the core.
    m0: usize,
    /// Current size (core plus extension rows).
    m: usize,
    /// Pivot `k`: its row, position and value.
    prow: Vec<u32>,
    ppos: Vec<u32>,
    pval: Vec<f64>,
    k_of_row: Vec<u32>,
    k_of_pos: Vec<u32>,
    /// L by pivot: rows `i` and multipliers (row `i` -= l · row `r_k`).
    lcol: Lists,
    /// L by row: pivots `k` and multipliers.
    lrow: Lists,
    /// U by pivot column: earlier pivots `j` and `u_jk`.
    ucol: Lists,
    /// U by pivot row: later pivots `j` and `u_kj`.
    urow: Lists,
    updates: Vec<Update>,
    upd_idx: Vec<u32>,
    upd_val: Vec<f64>,
    blocks: Vec<Block>,
    etas: usize,
    epoch: u64,
    /// Per position: the updates whose BTRAN gathers its value, as (update,
    /// slot, coefficient); in update order.
    readers: Vec<Vec<(u32, u32, f64)>>,
    /// Per position: the updates whose BTRAN starts from its value.
    owners: Vec<Vec<u32>>,
    /// BTRAN scratch: per update, the first of its accumulator slots.
    acc_off: Vec<u32>,
    acc: Vec<f64>,
    queued: Vec<bool>,
}

/// The active submatrix during elimination.
struct Active {
    /// Per position: (row, value) of its active entries.
    cols: Vec<Vec<(u32, f64)>>,
    /// Per row: positions of its active entries.
    rows: Vec<Vec<u32>>,
    /// Count buckets with doubly linked lists (columns by entries, rows by entries).
    col_head: Vec<u32>,
    col_next: Vec<u32>,
    col_prev: Vec<u32>,
    col_count: Vec<u32>,
    row_head: Vec<u32>,
    row_next: Vec<u32>,
    row_prev: Vec<u32>,
    row_count: Vec<u32>,
    col_done: Vec<bool>,
    row_done: Vec<bool>,
    /// Columns not yet pivoted or removed.
    cols_left: usize,
}

impl Active {
    fn new(m: usize) -> Self {
        Active {
            cols: vec![Vec::new(); m],
            rows: vec![Vec::new(); m],
            col_head: vec![NONE; m + 2],
            col_next: vec![NONE; m],
            col_prev: vec![NONE; m],
            col_count: vec![0; m],
            row_head: vec![NONE; m + 2],
            row_next: vec![NONE; m],
            row_prev: vec![NONE; m],
            row_count: vec![0; m],
            col_done: vec![false; m],
            row_done: vec![false; m],
            cols_left: m,
        }
    }

    fn link(head: &mut [u32], next: &mut [u32], prev: &mut [u32], count: u32, i: usize) {
        let c = (count as usize).min(head.len() - 1);
        next[i] = head[c];
        prev[i] = NONE;
        if head[c] != NONE {
            prev[head[c] as usize] = i as u32;
        }
        head[c] = i as u32;
    }

    fn unlink(head: &mut [u32], next: &mut [u32], prev: &mut [u32], count: u32, i: usize) {
        let c = (count as usize).min(head.len() - 1);
        if prev[i] != NONE {
            next[prev[i] as usize] = next[i];
        } else {
            head[c] = next[i];
        }
        if next[i] != NONE {
            prev[next[i] as usize] = prev[i];
        }
        next[i] = NONE;
        prev[i] = NONE;
    }

    fn set_col_count(&mut self, j: usize, n: u32) {
        Self::unlink(
            &mut self.col_head,
            &mut self.col_next,
            &mut self.col_prev,
            self.col_count[j],
            j,
        );
        self.col_count[j] = n;
        Self::link(
            &mut self.col_head,
            &mut self.col_next,
            &mut self.col_prev,
            n,
            j,
        );
    }

    fn set_row_count(&mut self, i: usize, n: u32) {
        Self::unlink(
            &mut self.row_head,
            &mut self.row_next,
            &mut self.row_prev,
            self.row_count[i],
            i,
        );
        self.row_count[i] = n;
        Self::link(
            &mut self.row_head,
            &mut self.row_next,
            &mut self.row_prev,
            n,
            i,
        );
    }

    fn remove_col(&mut self, j: usize) {
        Self::unlink(
            &mut self.col_head,
            &mut self.col_next,
            &mut self.col_prev,
            self.col_count[j],
            j,
        );
        self.col_done[j] = true;
        self.cols_left -= 1;
    }

    fn remove_row(&mut self, i: usize) {
        Self::unlink(
            &mut self.row_head,
            &mut self.row_next,
            &mut self.row_prev,
            self.row_count[i],
            i,
        );
        self.row_done[i] = true;
    }
}

impl Factor {
    /// Factorises the basis whose position `p` holds the column `col(p)`
    /// (entries `(row, value)`, rows `< m`).
    pub fn factorize<'a>(
        m: usize,
        col: impl Fn(usize) -> &'a [(u32, f64)],
        epoch: u64,
    ) -> Result<Factor, Singular> {
        let mut act = Active::new(m);
        // Exact capacities first: the elimination below allocates only
        // where fill-in grows a column.
        let mut per_row = vec![0u32; m];
        for p in 0..m {
            let c = col(p);
            act.cols[p].reserve_exact(c.len());
            for &(r, _) in c {
                per_row[r as usize] += 1;
            }
        }
        for (r, &n) in per_row.iter().enumerate() {
            act.rows[r].reserve_exact(n as usize);
        }
        for p in 0..m {
            for &(r, v) in col(p) {
                if v != 0.0 {
                    act.cols[p].push((r, v));
                    act.rows[r as usize].push(p as u32);
                }
            }
        }
        for p in 0..m {
            let n = act.cols[p].len() as u32;
            act.col_count[p] = n;
            Active::link(
                &mut act.col_head,
                &mut act.col_next,
                &mut act.col_prev,
                n,
                p,
            );
        }
        for r in 0..m {
            let n = act.rows[r].len() as u32;
            act.row_count[r] = n;
            Active::link(
                &mut act.row_head,
                &mut act.row_next,
                &mut act.row_prev,
                n,
                r,
            );
        }

        let mut prow = Vec::with_capacity(m);
        let mut ppos = Vec::with_capacity(m);
        let mut pval = Vec::with_capacity(m);
        // U rows as (position, value) off the diagonal; L columns as (row, l).
        let mut u_start = vec![0u32];
        let mut u_pos: Vec<u32> = Vec::new();
        let mut u_val: Vec<f64> = Vec::new();
        let mut l_start = vec![0u32];
        let mut l_row: Vec<u32> = Vec::new();
        let mut l_val: Vec<f64> = Vec::new();
        let mut bad_positions = Vec::new();
        // Scatter map: row -> index + 1 into the column being updated.
        let mut at = vec![0u32; m];
        let mut lbuf: Vec<(u32, f64)> = Vec::new();
        let mut ubuf: Vec<(u32, f64)> = Vec::new();

        for _ in 0..m {
            // Empty columns cannot be pivoted: the basis is singular there.
            while act.col_head[0] != NONE {
                let j = act.col_head[0] as usize;
                act.remove_col(j);
                bad_positions.push(j as u32);
            }
            let Some((r, c)) = choose_pivot(&act) else {
                break;
            };
            let piv = act.cols[c]
                .iter()
                .find(|e| e.0 as usize == r)
                .map_or(0.0, |e| e.1);
            // L: the other entries of column c.
            lbuf.clear();
            for &(i, v) in &act.cols[c] {
                if i as usize != r {
                    lbuf.push((i, v / piv));
                }
            }
            // U: row r's entries in the other active columns; eliminate.
            ubuf.clear();
            let row_r = std::mem::take(&mut act.rows[r]);
            for &j in &row_r {
                let j = j as usize;
                if j == c {
                    continue;
                }
                let col = &mut act.cols[j];
                let k = col.iter().position(|e| e.0 as usize == r);
                let Some(k) = k else { continue };
                let arj = col.swap_remove(k).1;
                ubuf.push((j as u32, arj));
                if lbuf.is_empty() {
                    let n = col.len() as u32;
                    act.set_col_count(j, n);
                    continue;
                }
                for (q, e) in col.iter().enumerate() {
                    at[e.0 as usize] = q as u32 + 1;
                }
                for &(i, l) in &lbuf {
                    let q = at[i as usize];
                    if q > 0 {
                        col[q as usize - 1].1 -= l * arj;
                    } else {
                        col.push((i, -l * arj));
                        act.rows[i as usize].push(j as u32);
                        at[i as usize] = col.len() as u32;
                    }
                }
                for e in col.iter() {
                    at[e.0 as usize] = 0;
                }
                let n = col.len() as u32;
                act.set_col_count(j, n);
            }
            // Column c leaves the rows of its entries.
            for &(i, _) in &lbuf {
                let row = &mut act.rows[i as usize];
                if let Some(k) = row.iter().position(|&p| p as usize == c) {
                    row.swap_remove(k);
                }
            }
            for &(i, _) in &lbuf {
                let n = act.rows[i as usize].len() as u32;
                act.set_row_count(i as usize, n);
            }
            act.cols[c].clear();
            act.remove_col(c);
            act.remove_row(r);
            prow.push(r as u32);
            ppos.push(c as u32);
            pval.push(piv);
            for &(j, v) in &ubuf {
                u_pos.push(j);
                u_val.push(v);
            }
            u_start.push(u_pos.len() as u32);
            for &(i, l) in &lbuf {
                l_row.push(i);
                l_val.push(l);
            }
            l_start.push(l_row.len() as u32);
        }
        if prow.len() < m {
            let mut positions: Vec<u32> = bad_positions;
            positions.extend((0..m as u32).filter(|&p| !act.col_done[p as usize]));
            positions.sort_unstable();
            positions.dedup();
            let rows = (0..m as u32)
                .filter(|&r| !act.row_done[r as usize])
                .collect();
            return Err(Singular { positions, rows });
        }

        let mut k_of_row = vec![NONE; m];
        let mut k_of_pos = vec![NONE; m];
        for k in 0..m {
            k_of_row[prow[k] as usize] = k as u32;
            k_of_pos[ppos[k] as usize] = k as u32;
        }
        // U rows by later pivot index.
        let urow = Lists {
            start: u_start,
            idx: u_pos.iter().map(|&p| k_of_pos[p as usize]).collect(),
            val: u_val,
        };
        let ucol = urow.transpose(m, m);
        let lcol = Lists {
            start: l_start,
            idx: l_row,
            val: l_val,
        };
        let lrow_by_row = lcol.transpose(m, m);
        Ok(Factor {
            m0: m,
            m,
            prow,
            ppos,
            pval,
            k_of_row,
            k_of_pos,
            lcol,
            lrow: lrow_by_row,
            ucol,
            urow,
            updates: Vec::new(),
            upd_idx: Vec::new(),
            upd_val: Vec::new(),
            blocks: Vec::new(),
            etas: 0,
            epoch,
            readers: vec![Vec::new(); m],
            owners: vec![Vec::new(); m],
            acc_off: vec![0],
            acc: Vec::new(),
            queued: Vec::new(),
        })
    }

    /// The current size.
    #[cfg(test)]
    pub fn dim(&self) -> usize {
        self.m
    }

    /// Etas since the last factorisation.
    pub fn etas(&self) -> usize {
        self.etas
    }

    /// The factorisation this factor comes from.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    /// Where the factor stands now.
    pub fn mark(&self) -> FactorMark {
        FactorMark {
            epoch: self.epoch,
            updates: self.updates.len(),
        }
    }

    /// Truncates the updates back to `mark`; false when the factor was
    /// refactorised since (then the caller refactorises).
    pub fn truncate(&mut self, mark: FactorMark) -> bool {
        if mark.epoch != self.epoch || mark.updates > self.updates.len() {
            return false;
        }
        while self.updates.len() > mark.updates {
            let n = self.updates.len() as u32 - 1;
            self.unindex(n);
            let u = self.updates.pop().expect("length checked");
            match u.kind {
                Kind::Eta => self.etas -= 1,
                Kind::Ext => self.m -= 1,
                Kind::Block => {
                    let b = self.blocks.pop().expect("a block per block update");
                    self.etas -= b.positions.len();
                }
            }
            self.upd_idx.truncate(u.start as usize);
            self.upd_val.truncate(u.start as usize);
        }
        true
    }

    /// Removes update `n` (the last) from the position indices.
    fn unindex(&mut self, n: u32) {
        let u = self.updates[n as usize];
        let drop_reader = |r: &mut Vec<(u32, u32, f64)>| {
            while r.last().is_some_and(|e| e.0 == n) {
                r.pop();
            }
        };
        match u.kind {
            Kind::Eta => {
                for &i in &self.upd_idx[u.start as usize..u.end as usize] {
                    drop_reader(&mut self.readers[i as usize]);
                }
                self.owners[u.pos as usize].pop();
            }
            Kind::Block => {
                let b = &self.blocks[u.pos as usize];
                for &(p, _, _) in &b.rest {
                    drop_reader(&mut self.readers[p as usize]);
                }
                for &p in &b.positions {
                    self.owners[p as usize].pop();
                }
            }
            Kind::Ext => {
                self.owners[u.pos as usize].pop();
                self.readers.pop();
                self.owners.pop();
            }
        }
        self.acc_off.pop();
        self.queued.pop();
    }

    /// Appends update bookkeeping: `slots` accumulator slots.
    fn index_slots(&mut self, slots: usize) {
        if self.acc_off.is_empty() {
            self.acc_off.push(0);
        }
        let last = self.acc_off[self.acc_off.len() - 1];
        self.acc_off.push(last + slots as u32);
        if self.acc.len() < (last as usize + slots) {
            self.acc.resize(last as usize + slots, 0.0);
        }
        self.queued.push(false);
    }

    /// Records a simplex pivot at position `p` with `α = B⁻¹ a_q` (over positions).
    pub fn push_eta(&mut self, p: usize, alpha: &SparseVec) {
        let start = self.upd_idx.len() as u32;
        for &i in &alpha.idx {
            let v = alpha.val[i as usize];
            if i as usize != p && v.abs() > DROP {
                self.upd_idx.push(i);
                self.upd_val.push(v);
            }
        }
        let n = self.updates.len() as u32;
        for k in start as usize..self.upd_idx.len() {
            let i = self.upd_idx[k] as usize;
            self.readers[i].push((n, 0, self.upd_val[k]));
        }
        self.owners[p].push(n);
        self.index_slots(1);
        self.updates.push(Update {
            kind: Kind::Eta,
            row: NONE,
            pos: p as u32,
            piv: alpha.val[p],
            start,
            end: self.upd_idx.len() as u32,
        });
        self.etas += 1;
    }

    /// Records a block pivot: the columns at `positions` replaced by columns
    /// whose `α = B⁻¹ a` are `alphas` (one per position, over positions).
    /// False (and nothing recorded) when the block `A_PP` is singular.
    pub fn push_block(&mut self, positions: &[u32], alphas: &[SparseVec]) -> bool {
        let k = positions.len();
        // A_PP[i][c] = α_c at position P_i, inverted by Gauss–Jordan with
        // partial pivoting.
        let mut a = vec![0.0; k * k];
        for (c, al) in alphas.iter().enumerate() {
            for (i, &p) in positions.iter().enumerate() {
                a[i * k + c] = al.val[p as usize];
            }
        }
        let Some(inv) = invert(&mut a, k) else {
            return false;
        };
        let mut rest = Vec::new();
        for (c, al) in alphas.iter().enumerate() {
            for &p in &al.idx {
                let v = al.val[p as usize];
                if v.abs() > DROP && !positions.contains(&p) {
                    rest.push((p, c as u32, v));
                }
            }
        }
        let n = self.updates.len() as u32;
        for &(p, c, v) in &rest {
            self.readers[p as usize].push((n, c, v));
        }
        for &p in positions {
            self.owners[p as usize].push(n);
        }
        self.index_slots(k);
        self.blocks.push(Block {
            positions: positions.to_vec(),
            inv,
            rest,
        });
        let at = self.upd_idx.len() as u32;
        self.updates.push(Update {
            kind: Kind::Block,
            row: NONE,
            pos: (self.blocks.len() - 1) as u32,
            piv: 0.0,
            start: at,
            end: at,
        });
        self.etas += k;
        true
    }

    /// Adds a row `row` and a position `pos` (both equal to the old size)
    /// whose basic column has `diag` in the new row; `entries` are the new
    /// row's entries in earlier positions' basic columns.
    pub fn push_ext(&mut self, row: usize, pos: usize, diag: f64, entries: &[(u32, f64)]) {
        debug_assert_eq!(row, self.m);
        debug_assert_eq!(pos, self.m);
        let start = self.upd_idx.len() as u32;
        for &(j, v) in entries {
            if v != 0.0 {
                self.upd_idx.push(j);
                self.upd_val.push(v);
            }
        }
        let n = self.updates.len() as u32;
        self.readers.push(Vec::new());
        self.owners.push(vec![n]);
        self.index_slots(0);
        self.updates.push(Update {
            kind: Kind::Ext,
            row: row as u32,
            pos: pos as u32,
            piv: diag,
            start,
            end: self.upd_idx.len() as u32,
        });
        self.m += 1;
    }

    /// FTRAN: solves `B x = a`. `a` (over rows) is consumed (left clear); `x`
    /// (over positions, clear on entry) receives the solution.
    pub fn ftran(&self, a: &mut SparseVec, x: &mut SparseVec) {
        let m0 = self.m0;
        // L, in pivot order.
        if a.idx.len() * 16 > m0 {
            for k in 0..m0 {
                let v = a.val[self.prow[k] as usize];
                if v.abs() <= DROP {
                    continue;
                }
                let (ix, ls) = self.lcol.get(k);
                for (&i, &l) in ix.iter().zip(ls) {
                    a.add(i as usize, -l * v);
                }
            }
        } else {
            let mut heap: BinaryHeap<Reverse<u32>> = a
                .idx
                .iter()
                .filter(|&&r| (r as usize) < m0)
                .map(|&r| Reverse(self.k_of_row[r as usize]))
                .collect();
            while let Some(Reverse(k)) = heap.pop() {
                let k = k as usize;
                let v = a.val[self.prow[k] as usize];
                if v.abs() <= DROP {
                    continue;
                }
                let (ix, ls) = self.lcol.get(k);
                for (&i, &l) in ix.iter().zip(ls) {
                    if a.add(i as usize, -l * v) {
                        heap.push(Reverse(self.k_of_row[i as usize]));
                    }
                }
            }
        }
        // U, in reverse pivot order (column form).
        if a.idx.len() * 16 > m0 {
            for k in (0..m0).rev() {
                let v = a.val[self.prow[k] as usize];
                if v.abs() <= DROP {
                    continue;
                }
                let xv = v / self.pval[k];
                x.set(self.ppos[k] as usize, xv);
                let (ix, us) = self.ucol.get(k);
                for (&j, &u) in ix.iter().zip(us) {
                    a.add(self.prow[j as usize] as usize, -u * xv);
                }
            }
        } else {
            let mut heap: BinaryHeap<u32> = a
                .idx
                .iter()
                .filter(|&&r| (r as usize) < m0)
                .map(|&r| self.k_of_row[r as usize])
                .collect();
            while let Some(k) = heap.pop() {
                let k = k as usize;
                let v = a.val[self.prow[k] as usize];
                if v.abs() <= DROP {
                    continue;
                }
                let xv = v / self.pval[k];
                x.set(self.ppos[k] as usize, xv);
                let (ix, us) = self.ucol.get(k);
                for (&j, &u) in ix.iter().zip(us) {
                    if a.add(self.prow[j as usize] as usize, -u * xv) {
                        heap.push(j);
                    }
                }
            }
        }
        // Updates in order.
        for u in &self.updates {
            let (s, e) = (u.start as usize, u.end as usize);
            match u.kind {
                Kind::Eta => {
                    let p = u.pos as usize;
                    let xp = x.val[p];
                    if xp.abs() <= DROP {
                        continue;
                    }
                    let xp = xp / u.piv;
                    x.val[p] = xp;
                    for (&i, &v) in self.upd_idx[s..e].iter().zip(&self.upd_val[s..e]) {
                        x.add(i as usize, -v * xp);
                    }
                }
                Kind::Block => {
                    let b = &self.blocks[u.pos as usize];
                    let k = b.positions.len();
                    let mut t = [0.0f64; MAX_BLOCK];
                    for (i, &p) in b.positions.iter().enumerate() {
                        t[i] = x.val[p as usize];
                    }
                    if t[..k].iter().all(|&v| v == 0.0) {
                        continue;
                    }
                    for (i, &p) in b.positions.iter().enumerate() {
                        let v: f64 = (0..k).map(|c| b.inv[i * k + c] * t[c]).sum();
                        x.set(p as usize, v);
                    }
                    let mut tn = [0.0f64; MAX_BLOCK];
                    for (i, &p) in b.positions.iter().enumerate() {
                        tn[i] = x.val[p as usize];
                    }
                    for &(p, c, v) in &b.rest {
                        if tn[c as usize] != 0.0 {
                            x.add(p as usize, -v * tn[c as usize]);
                        }
                    }
                }
                Kind::Ext => {
                    let mut v = a.val[u.row as usize];
                    for (&j, &c) in self.upd_idx[s..e].iter().zip(&self.upd_val[s..e]) {
                        v -= c * x.val[j as usize];
                    }
                    if v.abs() > DROP {
                        x.set(u.pos as usize, v / u.piv);
                    }
                }
            }
        }
        a.clear();
    }

    /// BTRAN: solves `Bᵀ z = e`. `e` (over positions) is consumed (left
    /// clear); `z` (over rows, clear on entry) receives the solution.
    pub fn btran(&mut self, e: &mut SparseVec, z: &mut SparseVec) {
        let m0 = self.m0;
        // Updates in reverse order, visiting only those a non-zero reaches:
        // each update accumulates the gather its transpose needs as the
        // values it reads change (scattered through `readers`).
        if !self.updates.is_empty() {
            let mut heap: BinaryHeap<u32> = BinaryHeap::new();
            let mut touched: Vec<u32> = Vec::new();
            let below = self.updates.len() as u32;
            for k in 0..e.idx.len() {
                let i = e.idx[k] as usize;
                let v = e.val[i];
                if v != 0.0 {
                    self.trigger(i, v, below, &mut heap, &mut touched);
                }
            }
            while let Some(n) = heap.pop() {
                let u = self.updates[n as usize];
                let off = self.acc_off[n as usize] as usize;
                match u.kind {
                    Kind::Eta => {
                        let p = u.pos as usize;
                        let old = e.val[p];
                        let new = (old - self.acc[off]) / u.piv;
                        if new != old {
                            e.set(p, new);
                            self.trigger(p, new - old, n, &mut heap, &mut touched);
                        }
                    }
                    Kind::Block => {
                        let k = self.blocks[u.pos as usize].positions.len();
                        let mut sv = [0.0f64; MAX_BLOCK];
                        for (c, v) in sv.iter_mut().enumerate().take(k) {
                            let p = self.blocks[u.pos as usize].positions[c] as usize;
                            *v = e.val[p] - self.acc[off + c];
                        }
                        for c in 0..k {
                            let b = &self.blocks[u.pos as usize];
                            let p = b.positions[c] as usize;
                            // z_P = A_PP⁻ᵀ s: column c of the inverse.
                            let zc: f64 = (0..k).map(|i| b.inv[i * k + c] * sv[i]).sum();
                            let old = e.val[p];
                            if zc != old {
                                e.set(p, zc);
                                self.trigger(p, zc - old, n, &mut heap, &mut touched);
                            }
                        }
                    }
                    Kind::Ext => {
                        let p = u.pos as usize;
                        let v = e.val[p];
                        if v.abs() <= DROP {
                            continue;
                        }
                        let zr = v / u.piv;
                        z.set(u.row as usize, zr);
                        for k in u.start as usize..u.end as usize {
                            let j = self.upd_idx[k] as usize;
                            let d = -self.upd_val[k] * zr;
                            e.add(j, d);
                            self.trigger(j, d, n, &mut heap, &mut touched);
                        }
                    }
                }
            }
            for &n in &touched {
                self.queued[n as usize] = false;
                let (a, b) = (
                    self.acc_off[n as usize] as usize,
                    self.acc_off[n as usize + 1] as usize,
                );
                for v in &mut self.acc[a..b] {
                    *v = 0.0;
                }
            }
        }
        // Uᵀ, in pivot order (row form): w over rows, written into z.
        if e.idx.len() * 16 > m0 {
            for k in 0..m0 {
                let v = e.val[self.ppos[k] as usize];
                if v.abs() <= DROP {
                    continue;
                }
                let w = v / self.pval[k];
                z.set(self.prow[k] as usize, w);
                let (ix, us) = self.urow.get(k);
                for (&j, &u) in ix.iter().zip(us) {
                    e.add(self.ppos[j as usize] as usize, -u * w);
                }
            }
        } else {
            let mut heap: BinaryHeap<Reverse<u32>> = e
                .idx
                .iter()
                .filter(|&&p| (p as usize) < m0)
                .map(|&p| Reverse(self.k_of_pos[p as usize]))
                .collect();
            while let Some(Reverse(k)) = heap.pop() {
                let k = k as usize;
                let v = e.val[self.ppos[k] as usize];
                if v.abs() <= DROP {
                    continue;
                }
                let w = v / self.pval[k];
                z.set(self.prow[k] as usize, w);
                let (ix, us) = self.urow.get(k);
                for (&j, &u) in ix.iter().zip(us) {
                    if e.add(self.ppos[j as usize] as usize, -u * w) {
                        heap.push(Reverse(j));
                    }
                }
            }
        }
        // Lᵀ, rows in reverse pivot order.
        if z.idx.len() * 16 > m0 {
            for k in (0..m0).rev() {
                let i = self.prow[k] as usize;
                let v = z.val[i];
                if v.abs() <= DROP {
                    continue;
                }
                let (ks, ls) = self.lrow.get(i);
                for (&kk, &l) in ks.iter().zip(ls) {
                    z.add(self.prow[kk as usize] as usize, -l * v);
                }
            }
        } else {
            let mut heap: BinaryHeap<u32> = z
                .idx
                .iter()
                .filter(|&&r| (r as usize) < m0)
                .map(|&r| self.k_of_row[r as usize])
                .collect();
            while let Some(k) = heap.pop() {
                let i = self.prow[k as usize] as usize;
                let v = z.val[i];
                if v.abs() <= DROP {
                    continue;
                }
                let (ks, ls) = self.lrow.get(i);
                for (&kk, &l) in ks.iter().zip(ls) {
                    let r = self.prow[kk as usize] as usize;
                    if z.add(r, -l * v) {
                        heap.push(kk);
                    }
                }
            }
        }
        e.clear();
    }
}

/// The largest block pivot.
pub(crate) const MAX_BLOCK: usize = 8;

/// Inverts the `k`×`k` row-major matrix `a` (destroyed) by Gauss–Jordan
/// elimination with partial pivoting; `None` when it is (nearly) singular.
fn invert(a: &mut [f64], k: usize) -> Option<Vec<f64>> {
    let mut inv = vec![0.0; k * k];
    for i in 0..k {
        inv[i * k + i] = 1.0;
    }
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for c in 0..k {
        let p = (c..k).max_by(|&i, &j| a[i * k + c].abs().total_cmp(&a[j * k + c].abs()))?;
        if a[p * k + c].abs() <= 1e-9 * scale.max(1e-300) {
            return None;
        }
        if p != c {
            for j in 0..k {
                a.swap(p * k + j, c * k + j);
                inv.swap(p * k + j, c * k + j);
            }
        }
        let d = a[c * k + c];
        for j in 0..k {
            a[c * k + j] /= d;
            inv[c * k + j] /= d;
        }
        for i in 0..k {
            if i != c {
                let f = a[i * k + c];
                if f != 0.0 {
                    for j in 0..k {
                        a[i * k + j] -= f * a[c * k + j];
                        inv[i * k + j] -= f * inv[c * k + j];
                    }
                }
            }
        }
    }
    Some(inv)
}

impl Factor {
    /// Position `i` changed by `delta` while BTRAN stands at update `below`:
    /// the earlier updates that read it accumulate the change, and those
    /// that read it or start from it are queued.
    #[inline]
    fn trigger(
        &mut self,
        i: usize,
        delta: f64,
        below: u32,
        heap: &mut BinaryHeap<u32>,
        touched: &mut Vec<u32>,
    ) {
        for &(n, c, v) in &self.readers[i] {
            if n >= below {
                break;
            }
            self.acc[(self.acc_off[n as usize] + c) as usize] += v * delta;
            if !self.queued[n as usize] {
                self.queued[n as usize] = true;
                touched.push(n);
                heap.push(n);
            }
        }
        for &n in &self.owners[i] {
            if n >= below {
                break;
            }
            if !self.queued[n as usize] {
                self.queued[n as usize] = true;
                touched.push(n);
                heap.push(n);
            }
        }
    }
}

/// Markowitz pivot choice: a column singleton, else a row singleton whose
/// entry passes the threshold, else the cheapest acceptable entry of the few
/// sparsest columns. `None` when nothing is left.
fn choose_pivot(act: &Active) -> Option<(usize, usize)> {
    // Column singletons: no multipliers, always stable.
    if act.col_head[1] != NONE {
        let c = act.col_head[1] as usize;
        let (r, v) = act.cols[c][0];
        if v.abs() > DROP {
            return Some((r as usize, c));
        }
    }
    // Row singletons.
    let mut r = act.row_head[1];
    let mut tries = 0;
    while r != NONE && tries < SEARCH_COLUMNS {
        let row = r as usize;
        if let Some(&c) = act.rows[row].first() {
            let c = c as usize;
            let col = &act.cols[c];
            let max = col.iter().map(|e| e.1.abs()).fold(0.0, f64::max);
            if let Some(e) = col.iter().find(|e| e.0 as usize == row) {
                if e.1.abs() >= THRESHOLD * max && e.1.abs() > DROP {
                    return Some((row, c));
                }
            }
        }
        r = act.row_next[row];
        tries += 1;
    }
    // Markowitz over the sparsest columns.
    let mut best: Option<(u64, f64, usize, usize)> = None;
    let mut seen = 0;
    for count in 1..act.col_head.len() {
        let mut c = act.col_head[count];
        while c != NONE {
            let col = &act.cols[c as usize];
            let max = col.iter().map(|e| e.1.abs()).fold(0.0, f64::max);
            for &(i, v) in col {
                if v.abs() < THRESHOLD * max || v.abs() <= DROP {
                    continue;
                }
                let cost = u64::from(act.row_count[i as usize] - 1) * (col.len() as u64 - 1);
                let better = match best {
                    None => true,
                    Some((bc, bv, _, _)) => cost < bc || (cost == bc && v.abs() > bv),
                };
                if better {
                    best = Some((cost, v.abs(), i as usize, c as usize));
                }
            }
            seen += 1;
            if (seen >= SEARCH_COLUMNS && best.is_some()) || seen >= act.cols_left {
                return best.map(|b| (b.2, b.3));
            }
            c = act.col_next[c as usize];
        }
    }
    best.map(|b| (b.2, b.3))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// A random sparse non-singular matrix (columns of (row, value)).
    fn random_matrix(rng: &mut Rng, m: usize, extra: usize) -> Vec<Vec<(u32, f64)>> {
        // A permuted diagonal plus random off-diagonal entries.
        let mut perm: Vec<usize> = (0..m).collect();
        for i in (1..m).rev() {
            perm.swap(i, rng.below(i + 1));
        }
        let mut cols: Vec<Vec<(u32, f64)>> = (0..m)
            .map(|p| vec![(perm[p] as u32, 2.0 + rng.unit())])
            .collect();
        for _ in 0..extra {
            let p = rng.below(m);
            let r = rng.below(m) as u32;
            if cols[p].iter().all(|e| e.0 != r) {
                cols[p].push((r, rng.unit() - 0.5));
            }
        }
        cols
    }

    fn dense_mul(cols: &[Vec<(u32, f64)>], x: &[f64], m: usize) -> Vec<f64> {
        let mut out = vec![0.0; m];
        for (p, col) in cols.iter().enumerate() {
            for &(r, v) in col {
                out[r as usize] += v * x[p];
            }
        }
        out
    }

    fn dense_mul_t(cols: &[Vec<(u32, f64)>], z: &[f64]) -> Vec<f64> {
        cols.iter()
            .map(|col| col.iter().map(|&(r, v)| v * z[r as usize]).sum())
            .collect()
    }

    fn solve_both(f: &mut Factor, cols: &[Vec<(u32, f64)>], m: usize, rng: &mut Rng) -> f64 {
        let mut worst: f64 = 0.0;
        // Dense right-hand sides take the sweeps, very sparse ones the heaps.
        for density in [0.3, 0.3, 0.001, 0.001, 0.0] {
            let mut a = SparseVec::with_len(m);
            let mut dense: Vec<f64> = (0..m)
                .map(|_| {
                    if rng.unit() < density {
                        rng.unit() - 0.5
                    } else {
                        0.0
                    }
                })
                .collect();
            let one = rng.below(m);
            dense[one] = 1.0;
            for (i, &v) in dense.iter().enumerate() {
                if v != 0.0 {
                    a.set(i, v);
                }
            }
            let mut x = SparseVec::with_len(m);
            f.ftran(&mut a, &mut x);
            let back = dense_mul(cols, &x.val, m);
            for i in 0..m {
                worst = worst.max((back[i] - dense[i]).abs());
            }
            let mut e = SparseVec::with_len(m);
            for (i, &v) in dense.iter().enumerate() {
                if v != 0.0 {
                    e.set(i, v);
                }
            }
            let mut z = SparseVec::with_len(m);
            f.btran(&mut e, &mut z);
            let back = dense_mul_t(cols, &z.val);
            for i in 0..m {
                worst = worst.max((back[i] - dense[i]).abs());
            }
        }
        worst
    }

    #[test]
    fn solves_with_the_core_and_with_etas_and_extensions() {
        let mut rng = Rng::new(7);
        for m in [1usize, 2, 5, 30, 200, 3000] {
            let mut cols = random_matrix(&mut rng, m, 3 * m);
            let mut f0 = Factor::factorize(m, |p| &cols[p], 0).unwrap();
            assert!(solve_both(&mut f0, &cols, m, &mut rng) < 1e-9, "core m={m}");
            let mut f = f0;
            // Pivots: replace a position's column by a random one.
            for _ in 0..10 {
                let mut newcol: Vec<(u32, f64)> = Vec::new();
                for r in 0..m {
                    if rng.unit() < 0.2 {
                        newcol.push((r as u32, rng.unit() - 0.5));
                    }
                }
                let mut a = SparseVec::with_len(f.dim());
                for &(r, v) in &newcol {
                    a.set(r as usize, v);
                }
                let mut alpha = SparseVec::with_len(f.dim());
                f.ftran(&mut a, &mut alpha);
                let Some(p) =
                    (0..f.dim()).max_by(|&i, &j| alpha.val[i].abs().total_cmp(&alpha.val[j].abs()))
                else {
                    continue;
                };
                if alpha.val[p].abs() < 0.1 {
                    continue;
                }
                f.push_eta(p, &alpha);
                cols[p] = newcol;
                assert!(
                    {
                        let n = f.dim();
                        solve_both(&mut f, &cols, n, &mut rng)
                    } < 1e-8,
                    "eta m={m}"
                );
            }
            // Block pivots: several positions replaced at once.
            for _ in 0..3 {
                let n = f.dim();
                let k = (1 + rng.below(5)).min(n);
                let mut positions: Vec<u32> = Vec::new();
                while positions.len() < k {
                    let p = rng.below(n) as u32;
                    if !positions.contains(&p) {
                        positions.push(p);
                    }
                }
                let mut newcols = Vec::new();
                let mut alphas = Vec::new();
                for &p in &positions {
                    // The old column plus noise keeps the block well conditioned.
                    let mut c = cols[p as usize].clone();
                    for r in 0..n {
                        if rng.unit() < 0.05 {
                            c.push((r as u32, 0.1 * (rng.unit() - 0.5)));
                        }
                    }
                    let mut a = SparseVec::with_len(n);
                    for &(r, v) in &c {
                        a.add(r as usize, v);
                    }
                    let mut al = SparseVec::with_len(n);
                    f.ftran(&mut a, &mut al);
                    alphas.push(al);
                    newcols.push(c);
                }
                if f.push_block(&positions, &alphas) {
                    for (&p, c) in positions.iter().zip(newcols) {
                        cols[p as usize] = c;
                    }
                    assert!(solve_both(&mut f, &cols, n, &mut rng) < 1e-8, "block m={m}");
                }
            }
            // Extensions: a new row whose basic column is a unit column.
            for _ in 0..5 {
                let n = f.dim();
                let mut entries: Vec<(u32, f64)> = Vec::new();
                for p in 0..n {
                    if rng.unit() < 0.1 {
                        entries.push((p as u32, rng.unit() - 0.5));
                    }
                }
                for &(p, v) in &entries {
                    cols[p as usize].push((n as u32, v));
                }
                cols.push(vec![(n as u32, -1.0)]);
                f.push_ext(n, n, -1.0, &entries);
                assert!(
                    {
                        let n = f.dim();
                        solve_both(&mut f, &cols, n, &mut rng)
                    } < 1e-8,
                    "ext m={m}"
                );
            }
            let mark = f.mark();
            f.push_ext(f.dim(), f.dim(), 1.0, &[]);
            assert!(f.truncate(mark));
            assert!(
                {
                    let n = f.dim();
                    solve_both(&mut f, &cols, n, &mut rng)
                } < 1e-8
            );
        }
    }

    #[test]
    fn a_singular_basis_names_its_positions_and_rows() {
        // Columns 0 and 1 are parallel; row 2 is covered only by them.
        let cols: Vec<Vec<(u32, f64)>> = vec![
            vec![(0, 1.0), (2, 1.0)],
            vec![(0, 2.0), (2, 2.0)],
            vec![(1, 1.0)],
        ];
        let e = Factor::factorize(3, |p| &cols[p], 0).unwrap_err();
        assert_eq!(e.positions.len(), 1);
        assert_eq!(e.rows.len(), 1);
        let empty: Vec<Vec<(u32, f64)>> = vec![vec![(0, 1.0)], vec![]];
        let e = Factor::factorize(2, |p| &empty[p], 0).unwrap_err();
        assert_eq!(e.positions, vec![1]);
        assert_eq!(e.rows, vec![1]);
    }
}
