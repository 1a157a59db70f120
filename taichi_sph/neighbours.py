"""Neighbour search on a uniform grid hash: an O(N) counting sort of particles into cells.

Every step the particles are counted per cell, the counts are prefix-summed into cell starts and
the particle records are physically reordered by cell (which also keeps neighbours close in
memory). Cells hold any number of particles. Particles outside the grid fall into the nearest
edge cell (clamping is 1-Lipschitz, so no neighbour is lost); periodic axes wrap the cell index
and use the minimum-image distance. DEAD particles sort into an extra bucket past the last cell
and are dropped, which is how the outflow removes particles without reallocation.

The cell walk, the periodic wrap and the minimum-image distance live only in
:meth:`CellGrid.for_each_neighbour`, the single neighbour-loop idiom of the code.

Performance (see assets/bench/NOTES.md): the scan also resets the counts for the next sort and
hands each cell a fill cursor, so a sort is a count, a blocked scan, a scatter and a copy; the
copy back can run a per-particle ``finish`` function (the scheme's equation of state) in the same
loop. None of this changes which pairs are visited or their order.
"""

import math

import taichi as ti

from .blocked import BlockedScan
from .state import DEAD, ParticleState, copy_record


@ti.func
def _no_finish(i: ti.i32):
    pass


@ti.data_oriented
class CellGrid:
    """Grid hash over the box ``lo .. hi`` with cells at least ``radius / cells_per_radius`` wide.

    ``periodic`` marks the axes that wrap; on those, the box length must be the period.
    ``deterministic`` serialises the scatter so that the order inside a cell, and with it every
    floating-point sum, is the same from run to run. The counts are prefix-summed by
    :class:`taichi_sph.blocked.BlockedScan` on every arch (no subgroup operations: see there why
    Taichi's PrefixSumExecutor is not used).
    """

    def __init__(self, lo, hi, radius: float, capacity: int, periodic=(False, False),
                 cells_per_radius: int = 2, deterministic: bool = False):
        self.lo = (float(lo[0]), float(lo[1]))
        self.length = (float(hi[0] - lo[0]), float(hi[1] - lo[1]))
        self.radius = float(radius)
        self.periodic = tuple(bool(p) for p in periodic)
        self.reach = int(cells_per_radius)      # cells walked on each side
        wanted = self.radius / self.reach
        n = []
        for axis in range(2):
            if self.periodic[axis]:
                cells = int(math.floor(self.length[axis] / wanted + 1e-9))
                if cells < 2 * self.reach + 1:
                    raise ValueError("periodic box shorter than the neighbour stencil")
            else:
                cells = max(1, int(math.ceil(self.length[axis] / wanted)))
            n.append(cells)
        self.n = tuple(n)
        self.cell_size = tuple(self.length[a] / self.n[a] if self.periodic[a] else wanted for a in range(2))
        self.n_cells = self.n[0] * self.n[1]
        self.deterministic = bool(deterministic)
        self.cell_count = ti.field(ti.i32, shape=self.n_cells + 1)   # zero between sorts (the scan resets it)
        self.cell_start = ti.field(ti.i32, shape=self.n_cells + 2)
        self.cell_fill = ti.field(ti.i32, shape=self.n_cells + 1)    # next free slot of each cell
        self.particle_cell = ti.field(ti.i32, shape=capacity)
        self._counts_dirty = False   # a sort stopped between its count and its scan
        self._scan_counts = BlockedScan(self.n_cells + 1)

    # ---- geometry helpers ------------------------------------------------------------------
    @ti.func
    def cell_coords(self, x: ti.math.vec2) -> ti.math.ivec2:
        c = ti.math.ivec2(0, 0)
        for a in ti.static(range(2)):
            k = ti.cast(ti.floor((x[a] - self.lo[a]) / self.cell_size[a]), ti.i32)
            if ti.static(self.periodic[a]):
                k = (k % self.n[a] + self.n[a]) % self.n[a]
            else:
                k = ti.min(ti.max(k, 0), self.n[a] - 1)
            c[a] = k
        return c

    @ti.func
    def min_image(self, r: ti.math.vec2) -> ti.math.vec2:
        """Separation vector, reduced to the nearest periodic image on periodic axes."""
        for a in ti.static(range(2)):
            if ti.static(self.periodic[a]):
                r[a] -= self.length[a] * ti.round(r[a] / self.length[a])
        return r

    @ti.func
    def wrap(self, x: ti.math.vec2) -> ti.math.vec2:
        """Position folded back into the box on periodic axes."""
        for a in ti.static(range(2)):
            if ti.static(self.periodic[a]):
                offset = x[a] - self.lo[a]
                x[a] = self.lo[a] + offset - self.length[a] * ti.floor(offset / self.length[a])
        return x

    # ---- the sort -------------------------------------------------------------------------
    def sort(self, state: ParticleState, finish=None) -> None:
        """Reorder ``state.p`` by cell, dropping DEAD particles; updates ``state.count``.

        ``finish``: an optional ``@ti.func finish(i)`` run on each particle right after it is
        copied back to slot i (same object every call, or the copy kernel recompiles)."""
        if self._counts_dirty:
            self._clear_counts()
        self._counts_dirty = True
        self._count(state.p, state.count)
        self._scan()
        self._counts_dirty = False
        if self.deterministic:
            self._scatter_serial(state.p, state.spare, state.count)
        else:
            self._scatter(state.p, state.spare, state.count)
        self._copy_back(state.p, state.spare, state.count, _no_finish if finish is None else finish)

    @ti.kernel
    def _clear_counts(self):
        for c in self.cell_count:
            self.cell_count[c] = 0

    @ti.kernel
    def _count(self, p: ti.template(), count: ti.template()):
        for i in range(count[None]):
            c = self.n_cells
            if p.kind[i] != DEAD:
                cc = self.cell_coords(p.x[i])
                c = cc[1] * self.n[0] + cc[0]
            self.particle_cell[i] = c
            ti.atomic_add(self.cell_count[c], 1)

    @ti.kernel
    def _scan(self):
        """Exclusive prefix sum of the counts into cell starts (the DEAD bucket last, so
        cell_start[n_cells] is the live count and cell_start[n_cells + 1] the total). Also sets
        each cell's fill cursor to its start and resets the count for the next sort, so no
        separate clearing loop is needed."""
        self._scan_counts.exclusive(self.cell_count, self._set_start)

    @ti.func
    def _set_start(self, c: ti.i32, start: ti.i32):
        self.cell_start[c] = start
        self.cell_fill[c] = start
        if c == self.n_cells:
            self.cell_start[c + 1] = start + self.cell_count[c]
        self.cell_count[c] = 0

    @ti.kernel
    def _scatter(self, p: ti.template(), spare: ti.template(), count: ti.template()):
        for i in range(count[None]):
            dst = ti.atomic_add(self.cell_fill[self.particle_cell[i]], 1)
            copy_record(p, i, spare, dst)

    @ti.kernel
    def _scatter_serial(self, p: ti.template(), spare: ti.template(), count: ti.template()):
        ti.loop_config(serialize=True)
        for i in range(count[None]):
            c = self.particle_cell[i]
            dst = self.cell_fill[c]
            self.cell_fill[c] += 1
            copy_record(p, i, spare, dst)

    @ti.kernel
    def _copy_back(self, p: ti.template(), spare: ti.template(), count: ti.template(), finish: ti.template()):
        live = self.cell_start[self.n_cells]
        for i in range(live):
            copy_record(spare, i, p, i)
            finish(i)
        count[None] = live

    # ---- the neighbour walk -----------------------------------------------------------------
    @ti.func
    def for_each_neighbour(self, i: ti.i32, x: ti.template(), task: ti.template(), acc: ti.template()):
        """Call ``task(i, j, r_ij, r2, acc)`` for every j != i with |r_ij| < radius.

        ``x`` is the position field (already sorted by cell); r_ij = x_i - x_j (minimum image).
        On a non-periodic x axis the 2*reach+1 cells of one row are contiguous in memory, so each
        row is one span of particle indices.
        """
        x_i = x[i]
        c = self.cell_coords(x_i)
        r_max2 = self.radius * self.radius
        for dy in ti.static(range(-self.reach, self.reach + 1)):
            cy = c[1] + dy
            row_ok = True
            if ti.static(self.periodic[1]):
                cy = (cy + self.n[1]) % self.n[1]
            else:
                row_ok = 0 <= cy < self.n[1]
            if row_ok:
                if ti.static(self.periodic[0]):
                    for dx in ti.static(range(-self.reach, self.reach + 1)):
                        cell = cy * self.n[0] + (c[0] + dx + self.n[0]) % self.n[0]
                        for j in range(self.cell_start[cell], self.cell_start[cell + 1]):
                            self._visit(i, j, x_i, x, r_max2, task, acc)
                else:
                    first = cy * self.n[0] + ti.max(c[0] - self.reach, 0)
                    last = cy * self.n[0] + ti.min(c[0] + self.reach, self.n[0] - 1)
                    for j in range(self.cell_start[first], self.cell_start[last + 1]):
                        self._visit(i, j, x_i, x, r_max2, task, acc)

    @ti.func
    def _visit(self, i, j, x_i, x: ti.template(), r_max2, task: ti.template(), acc: ti.template()):
        if j != i:
            r = self.min_image(x_i - x[j])
            r2 = r.dot(r)
            if r2 < r_max2:
                task(i, j, r, r2, acc)

