"""The build of a mesh's signed-distance grid (:class:`~.sdf_grid.SDFGrid`); its cache on disk,
by content, is :mod:`.sdf_cache`.

Build (:func:`build_grid`), on a regular grid of spacing h over the mesh's box padded by
``band_m + 2 h``:

1. *Layer 0, exact.* Every (node, triangle) pair within ``1.5 h`` of each other gets its exact
   distance (:mod:`.triangles`); each node keeps its closest triangle. The pairs come from
   the grid columns along the axis nearest each triangle's normal, within the slab
   ``|n · (x - a)| <= 1.5 h`` (large triangles halved first). The layer is a sheet around the
   surface that no 6-connected path of the grid crosses.
2. *Candidates elsewhere.* A Euclidean distance transform gives every other node its nearest
   layer-0 node, whose triangle is its candidate. Nodes within ``band_m`` of the surface then
   pass their best triangle on (Jacobi passes): each tries its 6 grid neighbours' triangles and
   the 3 triangles sharing an edge with its own, until nothing improves (at most
   :data:`BAND_PASSES`). Each node stores its exact distance to its best candidate: an upper
   bound of the true distance, equal to it unless the closest triangle is none of the
   candidates (on the mug: within 1 µm in the band, within 0.4 mm beyond it).
3. *Sign.* Layer-0 nodes take the sign of their closest feature's angle-weighted pseudonormal
   (exact for a watertight mesh), or, for a mesh that stays open after its repair, of its
   generalised winding number (inside where it exceeds one half; :mod:`.winding`), and so do
   all its other nodes (holes may connect its inside and outside: the band's nodes each, the
   far ones from a 4 times coarser grid). For a closed mesh the other nodes form connected
   regions that never touch the surface; each region takes the sign most of its layer-0
   neighbours have.
"""

from __future__ import annotations

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy import ndimage

from .sdf_grid import Array, GridSettings, SDFGrid
from .triangles import FACE, TriangleSet, closest_offsets, signed_distances
from .winding import inside

#: Most passes of the band's neighbour search (each: a node tries its 6 neighbours' triangles
#: and its own triangle's 3 edge neighbours; later passes only near nodes that improved). On the
#: mug the band is exact to 1 µm after 3 passes.
BAND_PASSES = 6
#: Band nodes handled at once (bounds the memory of a pass).
BAND_CHUNK = 200_000
#: An open mesh's far nodes take the winding number of a grid this many times coarser.
FAR_STRIDE = 4
#: Layer 0's half-width, in grid spacings.
LAYER0_SPACINGS = 1.5
#: Large triangles are halved until their edges are at most this many spacings (pair search).
PIECE_SPACINGS = 64.0
#: The neighbours a band node asks for their triangles: itself first, then its 6 neighbours.
STENCIL = np.array([[0, 0, 0], [-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1],
                    [0, 0, 1]])



# --- build ----------------------------------------------------------------------------------


def grid_box(mesh: trimesh.Trimesh, settings: GridSettings) -> tuple[Array, float, tuple]:
    """Origin, spacing and node counts of the grid for ``mesh``."""
    h = settings.resolution_m
    lo, hi = np.asarray(mesh.bounds, dtype=float)
    for _ in range(100):
        pad = settings.band_m + 2 * h
        n = np.ceil((hi - lo + 2 * pad) / h).astype(int) + 1
        if np.prod(n.astype(float)) <= settings.max_nodes:
            break
        h *= 1.1
    origin = 0.5 * (lo + hi) - 0.5 * h * (n - 1)
    return origin, h, tuple(int(k) for k in n)


def _pieces(tri: Array, max_edge: float) -> tuple[Array, NDArray[np.intp]]:
    """Halve triangles (F, 3, 3) across their longest edge until every edge is at most
    ``max_edge``; the pieces (P, 3, 3) and the triangle each came from."""
    done, done_parent = [], []
    parent = np.arange(len(tri))
    while len(tri):
        edge = np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=-1)  # edges 01, 12, 20
        small = edge.max(axis=1) <= max_edge
        done.append(tri[small])
        done_parent.append(parent[small])
        tri, parent, edge = tri[~small], parent[~small], edge[~small]
        first = np.argmax(edge, axis=1)  # the longest edge runs from vertex `first`
        order = (first[:, None] + np.arange(3)) % 3
        t = np.take_along_axis(tri, order[:, :, None], axis=1)
        mid = 0.5 * (t[:, 0] + t[:, 1])
        tri = np.concatenate([np.stack([t[:, 0], mid, t[:, 2]], 1),
                              np.stack([mid, t[:, 1], t[:, 2]], 1)])
        parent = np.concatenate([parent, parent])
    return np.concatenate(done), np.concatenate(done_parent)


def _layer0(ts: TriangleSet, tri: Array, origin: Array, h: float,
            n: tuple) -> tuple[NDArray[np.intp], NDArray[np.intp], Array]:
    """Nodes within ``LAYER0_SPACINGS h`` of the surface: flat node ids, closest triangle,
    signed distance (exact).

    Candidate pairs: for each piece of a triangle, the grid columns along the axis closest to
    its normal, and in each column the nodes inside the slab ``|n · (x - a)| <= width`` (and
    the piece's bounding box and sphere)."""
    width = LAYER0_SPACINGS * h
    pieces, parent = _pieces(tri, PIECE_SPACINGS * h)
    shape = np.array(n)
    lo = np.clip(np.ceil((pieces.min(1) - width - origin) / h), 0, shape - 1).astype(np.intp)
    hi = np.clip(np.floor((pieces.max(1) + width - origin) / h), 0, shape - 1).astype(np.intp)
    centre = pieces.mean(axis=1)
    reach = np.linalg.norm(pieces - centre[:, None], axis=-1).max(axis=1) + width
    normal = ts.pseudonormals[parent, FACE]
    size = np.linalg.norm(normal, axis=1, keepdims=True)
    # a sliver trimesh gives no normal (a union's seams): any plane; its edges are its
    # neighbours' and they find its nodes
    normal = np.where(size > 0, normal / np.where(size > 0, size, 1.0), [0.0, 0.0, 1.0])
    # the plane in grid units: n · ijk = level, with the slab's half-width width / h
    level = (np.einsum("ij,ij->i", normal, ts.a[parent] - origin)) / h
    dominant = np.argmax(np.abs(normal), axis=1)
    nodes, faces = [], []
    for a in range(3):
        u, v = [k for k in range(3) if k != a]
        ids = np.flatnonzero(dominant == a)
        cu, cv = hi[ids, u] - lo[ids, u] + 1, hi[ids, v] - lo[ids, v] + 1
        cols = cu * cv
        piece = np.repeat(ids, cols)
        local = np.arange(cols.sum()) - np.repeat(np.cumsum(cols) - cols, cols)
        iu = lo[piece, u] + local // np.repeat(cv, cols)
        iv = lo[piece, v] + local % np.repeat(cv, cols)
        rest = level[piece] - normal[piece, u] * iu - normal[piece, v] * iv
        na = normal[piece, a]
        half = LAYER0_SPACINGS / np.abs(na)
        ia_lo = np.maximum(np.ceil(rest / na - half), lo[piece, a]).astype(np.intp)
        ia_hi = np.minimum(np.floor(rest / na + half), hi[piece, a]).astype(np.intp)
        count = np.maximum(ia_hi - ia_lo + 1, 0)
        k = np.repeat(np.arange(len(piece)), count)
        ia = ia_lo[k] + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        ijk = np.empty((len(k), 3), dtype=np.intp)
        ijk[:, a], ijk[:, u], ijk[:, v] = ia, iu[k], iv[k]
        d = origin + h * ijk - centre[piece[k]]
        keep = np.einsum("ij,ij->i", d, d) <= reach[piece[k]] ** 2
        nodes.append(np.ravel_multi_index(tuple(ijk[keep].T), n))
        faces.append(parent[piece[k[keep]]])
    node, face = np.concatenate(nodes), np.concatenate(faces)  # a node may come twice
    dist = np.sqrt(_pair_d2(ts, origin, h, n, node, face))
    best = np.full(int(np.prod(n)), np.inf)
    np.minimum.at(best, node, dist)
    win = dist == best[node]
    closest = np.empty(len(best), dtype=np.intp)
    closest[node[win]] = face[win]  # ties (a shared edge or vertex): any of the equals
    node = np.flatnonzero(best <= width)
    xyz = origin + h * np.stack(np.unravel_index(node, n), -1)
    return node, closest[node], signed_distances(ts, xyz, closest[node])


def build_grid(mesh: trimesh.Trimesh, settings: GridSettings | None = None,
               closed: bool = True) -> SDFGrid:
    """The signed-distance grid of a mesh (see the module notes): signs from pseudonormals
    when ``closed`` (watertight, consistently wound), else from the winding number. Trusted:
    the mesh is checked and repaired by :func:`handgrasp.objects.mesh.read_mesh`."""
    settings = settings or GridSettings()
    origin, h, n = grid_box(mesh, settings)
    ts = TriangleSet.from_mesh(mesh)
    adjacent = _edge_neighbours(mesh)
    node0, face0, sd0 = _layer0(ts, np.asarray(mesh.triangles, dtype=float), origin, h, n)
    if not closed:
        xyz = origin + h * np.stack(np.unravel_index(node0, n), -1)
        sd0 = np.where(inside(np.asarray(mesh.vertices), np.asarray(mesh.faces), xyz),
                       -np.abs(sd0), np.abs(sd0))
    in0 = np.zeros(n, dtype=bool)
    in0.reshape(-1)[node0] = True
    face_of = np.full(int(np.prod(n)), -1, dtype=np.int32)
    face_of[node0] = face0
    # 2. every other node: the triangle of its nearest layer-0 node
    edt, nearest = ndimage.distance_transform_edt(~in0, return_indices=True)
    cand = face_of[np.ravel_multi_index(tuple(nearest), n).reshape(-1)]  # flat, int32
    del nearest
    values = np.empty(int(np.prod(n)))
    values[node0] = sd0
    rest = ~in0.reshape(-1)
    band = rest & (edt.reshape(-1) * h <= settings.band_m - LAYER0_SPACINGS * h)
    del edt
    far = np.flatnonzero(rest & ~band)
    values[far] = np.sqrt(_pair_d2(ts, origin, h, n, far, cand[far]))
    _band_passes(ts, adjacent, origin, h, n, band, cand, values)
    if not closed:  # holes may join the inside and the outside: sign every node on its own
        _winding_signs(mesh, values, band, far, origin, h, n)
        return SDFGrid(origin, h, values.reshape(n).astype(np.float32))
    values = values.reshape(n)
    _vote_signs(values, rest.reshape(n), in0)
    return SDFGrid(origin, h, values.astype(np.float32))


def _band_passes(ts: TriangleSet, adjacent: NDArray[np.intp], origin: Array, h: float,
                 n: tuple, band: NDArray[np.bool_], cand: NDArray[np.int32],
                 values: Array) -> None:
    """Step 2's passes over the band nodes, in place: each takes the nearest of the triangles
    of its stencil's nodes and their edge neighbours (``cand``, flat, and its distance in
    ``values``); later passes only where a neighbour's triangle improved."""
    # band nodes are >= 2 nodes inside the box (its padding): their neighbours need no clipping
    steps = np.array([n[1] * n[2], n[2], 1])
    stencil = STENCIL @ steps
    active = band
    for _ in range(BAND_PASSES):
        node = np.flatnonzero(active)
        if len(node) == 0:
            break
        improved = np.zeros(len(node), dtype=bool)
        best = np.empty(len(node), dtype=np.int32)
        for s in range(0, len(node), BAND_CHUNK):
            part = node[s:s + BAND_CHUNK]
            around = cand[part[:, None] + stencil]  # (m, 7): its own triangle first
            tried = np.concatenate([around, adjacent[around[:, 0]]], axis=1)
            dist, best[s:s + BAND_CHUNK], own = _least(ts, origin, h, n, part, tried)
            values[part] = dist
            improved[s:s + BAND_CHUNK] = own - dist > 1e-7  # not a tie at an edge or vertex
        cand[node] = best  # Jacobi: every node of the pass saw the same candidates
        changed = np.zeros(n, dtype=bool)
        changed.reshape(-1)[node[improved]] = True
        active = band & ndimage.binary_dilation(
            changed, ndimage.generate_binary_structure(3, 1)).reshape(-1)


def _vote_signs(values: Array, rest: NDArray[np.bool_], in0: NDArray[np.bool_]) -> None:
    """Step 3, in place on the grid ``values``: the sign of each connected region off layer 0
    (``rest``), by the vote of the layer-0 nodes (``in0``) next to it."""
    labels, count = ndimage.label(rest)
    votes = np.zeros(count + 1)
    sign0 = np.sign(values) * in0
    for axis in range(3):
        for lo, hi in ((slice(None, -1), slice(1, None)), (slice(1, None), slice(None, -1))):
            a = [slice(None)] * 3
            b = [slice(None)] * 3
            a[axis], b[axis] = lo, hi
            votes += np.bincount(labels[tuple(a)].ravel(), sign0[tuple(b)].ravel(), count + 1)
    region_sign = np.where(votes < 0, -1.0, 1.0)
    values[rest] *= region_sign[labels[rest]]


def _winding_signs(mesh: trimesh.Trimesh, values: Array, band: NDArray[np.bool_],
                   far: NDArray[np.intp], origin: Array, h: float, n: tuple) -> None:
    """Signs of an open mesh's nodes off layer 0, in place: the winding number at every band
    node, and at the nodes of a grid :data:`FAR_STRIDE` times coarser for the far ones (each
    takes its nearest coarse node's; they are farther than the band from the surface)."""
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    node = np.flatnonzero(band)
    xyz = origin + h * np.stack(np.unravel_index(node, n), -1)
    values[node] = np.where(inside(v, f, xyz), -1.0, 1.0) * np.abs(values[node])
    if len(far) == 0:
        return
    ijk = np.stack(np.unravel_index(far, n), -1)
    coarse = np.round(ijk / FAR_STRIDE).astype(np.intp)
    keys, which = np.unique(coarse, axis=0, return_inverse=True)
    sign = np.where(inside(v, f, origin + h * FAR_STRIDE * keys), -1.0, 1.0)
    values[far] = sign[which.reshape(-1)] * np.abs(values[far])


def _edge_neighbours(mesh: trimesh.Trimesh) -> NDArray[np.intp]:
    """The 3 faces sharing an edge with each face, (F, 3) (a watertight mesh has 3)."""
    pairs = np.asarray(mesh.face_adjacency, dtype=np.intp)
    both = np.concatenate([pairs, pairs[:, ::-1]])
    both = both[np.argsort(both[:, 0], kind="stable")]
    out = np.repeat(np.arange(len(mesh.faces))[:, None], 3, axis=1)
    start = np.searchsorted(both[:, 0], np.arange(len(mesh.faces)))
    count = np.bincount(both[:, 0], minlength=len(mesh.faces))
    for k in range(3):
        has = count > k
        out[has, k] = both[start[has] + k, 1]
    return out


def _pair_d2(ts: TriangleSet, origin: Array, h: float, n: tuple, node: NDArray[np.intp],
             face: NDArray[np.integer], chunk: int = 100_000) -> Array:
    """Squared distances of pairs (node (flat id), triangle), in chunks that stay in the CPU
    cache (2-3x faster per pair than one call on millions)."""
    out = np.empty(len(face))
    for s in range(0, len(face), chunk):
        xyz = origin + h * np.stack(np.unravel_index(node[s:s + chunk], n), -1)
        offset, _ = closest_offsets(ts, xyz, face[s:s + chunk])
        out[s:s + chunk] = np.einsum("ij,ij->i", offset, offset)
    return out


def _least(ts: TriangleSet, origin: Array, h: float, n: tuple, node: NDArray[np.intp],
           cand: NDArray[np.integer]) -> tuple[Array, NDArray[np.integer], Array]:
    """Least exact distance from nodes (m,) (flat ids) to their candidate triangles (m, k),
    which triangle gave it, and the distance to the first candidate; each distinct (node,
    triangle) pair is measured once."""
    own = cand[:, 0]
    cand = np.sort(cand, axis=1)
    fresh = np.ones(cand.shape, dtype=bool)
    fresh[:, 1:] = cand[:, 1:] != cand[:, :-1]
    row, col = np.nonzero(fresh)  # row-major: each row's pairs together, every row present
    face = cand[row, col]
    d2 = _pair_d2(ts, origin, h, n, node[row], face)
    starts = np.flatnonzero(np.r_[True, row[1:] != row[:-1]])
    least = np.minimum.reduceat(d2, starts)
    hit = np.flatnonzero(d2 == least[row])
    first = hit[np.r_[True, row[hit][1:] != row[hit][:-1]]]  # the first least of each row
    mine = face == own[row]
    own_d2 = np.empty(len(node))
    own_d2[row[mine]] = d2[mine]
    return np.sqrt(d2[first]), face[first], np.sqrt(own_d2)
