"""The common time base of a corpus written to a Zarr store block by block.

:func:`~dynmodel.alignment.common.align_to_common_time_base` builds the whole aligned dataset in
memory (each sequence's trajectory on the reference's frames, its own trajectory, time maps):
for tens of thousands of sequences that is gigabytes. :func:`align_to_zarr` computes the
shortest-path tree once on the whole graph (which holds only costs, and warping paths for the
tree's edges), then aligns the sequences a block at a time and appends each block to the store
along ``sequence``, so that only one block's arrays are in memory; reading the trajectories from a
lazily opened Zarr store (``dynmodel.io.store.open_dataset(path, load=False)``), only the
sequences of the block (and those on their tree paths) are read.

Each block is aligned by ``align_to_common_time_base`` itself, on the block's sequences and those
on their paths to the reference, with the graph cut down to the tree's edges among them: the path
of every sequence is then the whole graph's (a tree has one path between two nodes), and its warp,
time maps and costs are the same computation, so the store holds, bit for bit, what
``align_to_common_time_base(trajectories, graph=graph)`` returns (the tests check it; the
attributes that summarise all sequences are computed over all of them). The store is written
atomically (:class:`dynmodel.io.store.atomic_path`): a failure in any block leaves no store.

Examples
--------
>>> import tempfile, pathlib
>>> import xarray as xr
>>> from dynmodel.alignment.synthetic import synthetic_family
>>> from dynmodel.alignment.sparse import sparse_alignment_graph
>>> ds = synthetic_family(n_sequences=12, n_frames=30, seed=3).trajectories
>>> g = sparse_alignment_graph(ds, n_neighbors=4)
>>> out = align_to_zarr(ds, pathlib.Path(tempfile.mkdtemp()) / "aligned.zarr", g, block_size=5)
>>> aligned = xr.open_zarr(out)
>>> aligned.sizes["sequence"], aligned["trajectory"].chunks[0]
(12, (5, 5, 2))
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import xarray as xr

from .. import _dims as D
from .._validation import check_int
from .graph import AlignmentGraph, PathsOnDemand, _sparse_cost_matrix, medoid, sequences_from_dataset, shortest_path_tree

__all__ = ["align_to_zarr"]

_SUMMARY_ATTRS = {"frozen_fraction_raw_path": "frozen_fraction", "frozen_fraction_time_map": "map_frozen_fraction"}


def _subgraph(graph: AlignmentGraph, members: list[int], parent: dict) -> AlignmentGraph:
    """The tree edges among ``members`` (closed under ``parent``), with the graph's warping paths."""
    where = {v: k for k, v in enumerate(members)}
    edges = np.array(sorted((min(where[v], where[parent[v]]), max(where[v], where[parent[v]]))
                            for v in members if v in parent), np.int64).reshape(-1, 2)
    costs = np.array([graph.cost_between(members[a], members[b]) for a, b in edges.tolist()])
    results = {(a, b): graph.results[members[a], members[b]] for a, b in edges.tolist()}
    cost = _sparse_cost_matrix(len(members), edges, costs)
    return AlignmentGraph([graph.names[v] for v in members], [graph.lengths[v] for v in members], cost, results,
                          graph.normalized, graph.parameters)


def _fixed_strings(ds: xr.Dataset, width: int) -> xr.Dataset:
    """Text variables as fixed-width text of ``width`` characters, the same in every block (what
    ``save_dataset`` writes, and what the schema reads back as text)."""
    for name in list(ds.variables):
        if ds[name].dtype.kind in "UO":
            ds[name] = ds[name].astype(f"<U{width}")
    return ds


def _text_width(trajectories: xr.Dataset, tree: dict) -> int:
    from .graph import path_text

    texts = [path_text(p) for p, _ in tree.values()] + list(tree)
    for coord in (D.SPEAKER, D.UTTERANCE, D.SOURCE):
        if coord in trajectories.coords:
            texts += [str(v) for v in trajectories[coord].values.tolist()]
    return max(1, max(len(t) for t in texts))


def align_to_zarr(trajectories: xr.Dataset, path, graph: AlignmentGraph, reference: str | None = None,
                  block_size: int = 1000, **align_kwargs) -> Path:
    """Align every sequence to the common time base and write the result block by block.

    Parameters
    ----------
    trajectories : xarray.Dataset
        A ``trajectories`` dataset, in memory or opened lazily from a Zarr store (then only each
        block's sequences, and those on their paths, are read).
    path : path-like
        The ``.zarr`` store to write (replaced atomically if it exists).
    graph : AlignmentGraph
        The alignment graph of ``trajectories`` (e.g.
        :func:`~dynmodel.alignment.sparse.sparse_alignment_graph`, on a cluster or not), built
        with the settings given in ``align_kwargs``.
    reference : str, optional
        The reference; default the graph's medoid.
    block_size : int
        Sequences aligned and written at a time (the store's chunks along ``sequence``).
    **align_kwargs
        As for :func:`~dynmodel.alignment.common.align_to_common_time_base` (``weights``,
        ``step_pattern``, ``smooth``, ``normalized``, ``weights_method``, ``seed``, ...), with the
        face features (``features="face"``, the default): features computed over the whole corpus
        (audio, smoothing) are not block by block.

    Returns
    -------
    pathlib.Path
        The store: an ``aligned`` dataset, checked against its schema, equal to
        ``align_to_common_time_base(trajectories, graph=graph, reference=reference, ...)``.

    Raises
    ------
    ValueError
        A path not ending in ``.zarr``; a graph of other sequences; other features than the
        face's; and what ``align_to_common_time_base`` raises (no store is left then).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np, xarray as xr
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> from dynmodel.alignment.graph import alignment_graph
    >>> from dynmodel.alignment.common import align_to_common_time_base
    >>> ds = synthetic_family(n_sequences=6, n_frames=30, seed=3).trajectories
    >>> g = alignment_graph(ds)
    >>> out = align_to_zarr(ds, pathlib.Path(tempfile.mkdtemp()) / "aligned.zarr", g, block_size=4)
    >>> whole = align_to_common_time_base(ds, graph=g)
    >>> bool(np.array_equal(xr.open_zarr(out)["time_map"].values, whole["time_map"].values))
    True
    """
    from ..io.store import atomic_path
    from ..schema import validate
    from .common import align_to_common_time_base

    path = Path(os.fspath(path))
    if path.suffix != ".zarr":
        raise ValueError(f"Invalid value for 'path': the path of a '.zarr' store, got {str(path)!r}.")
    block_size = check_int("block_size", block_size, low=1)
    if align_kwargs.get("features", "face") != "face":
        raise ValueError(f"Invalid value for 'features': align_to_zarr aligns on the face features ('face'), got "
                         f"{align_kwargs['features']!r}; use align_to_common_time_base for features computed over "
                         "the whole corpus.")
    if "graph" in align_kwargs:
        raise TypeError("pass the graph as 'graph', once.")
    names = [str(v) for v in trajectories[D.SEQUENCE].values]
    if list(graph.names) != names:
        raise ValueError(f"'graph' has other sequences than 'trajectories' ({len(graph.names)} and {len(names)} "
                         "sequences, or another order); build it from these trajectories.")
    reference = medoid(graph) if reference is None else str(reference)
    tree = shortest_path_tree(graph, reference)
    index = {name: k for k, name in enumerate(names)}
    parent = {index[name]: index[p[1]] for name, (p, _) in tree.items() if len(p) > 1}
    if isinstance(graph.results, PathsOnDemand):  # every tree edge's warping path, in threads
        graph.results.compute(sorted((min(v, u), max(v, u)) for v, u in parent.items()))
    edge_cost = graph.to_dataarray()
    width = _text_width(trajectories, tree)
    n_frames = int(trajectories.sizes[D.FRAME])
    summary = {key: [] for key in _SUMMARY_ATTRS}
    filled, warnings, attrs = 0, [], None
    with atomic_path(path, directory=True) as tmp:
        for k0 in range(0, len(names), block_size):
            block = list(range(k0, min(k0 + block_size, len(names))))
            members = set(block)
            for v in block:  # and every sequence on the way to the reference
                while v in parent and parent[v] not in members:
                    v = parent[v]
                    members.add(v)
            members = sorted(members | {index[reference]})
            part_input = trajectories.isel({D.SEQUENCE: members}).load()
            part = align_to_common_time_base(part_input, reference=reference, graph=_subgraph(graph, members, parent),
                                             **align_kwargs)
            part = part.isel({D.SEQUENCE: [members.index(v) for v in block]})
            part = part.drop_vars([v for v in ("edge_cost", "sparse_edge_cost", "edge_sequence", "edge_peer", D.PEER)
                                   if v in part.variables])
            if "source_trajectory" in part and part.sizes[D.FRAME] < n_frames:
                part = part.pad({D.FRAME: (0, n_frames - part.sizes[D.FRAME])})
            if edge_cost.dims == (D.SEQUENCE, D.PEER):
                part["edge_cost"] = edge_cost.isel({D.SEQUENCE: block}).assign_coords(
                    {D.SEQUENCE: part[D.SEQUENCE].values, D.PEER: names})
            for key, var in _SUMMARY_ATTRS.items():
                summary[key].extend(part[var].values.tolist())
            filled += sequences_from_dataset(trajectories.isel({D.SEQUENCE: block}))[1]
            for line in str(part.attrs.get("dynmodel_warnings", "")).split("\n"):
                if line and line not in warnings:
                    warnings.append(line)
            attrs = dict(part.attrs) if attrs is None else attrs
            part = _fixed_strings(part, width)
            part.attrs = {}
            if k0 == 0:
                encoding = {v: {"chunks": (block_size,) + part[v].shape[1:]} for v in part.data_vars
                            if part[v].dims[:1] == (D.SEQUENCE,)}
                part.to_zarr(tmp, mode="w", zarr_format=2, consolidated=False, encoding=encoding)
            else:
                part.to_zarr(tmp, append_dim=D.SEQUENCE, zarr_format=2, consolidated=False)
        for key in _SUMMARY_ATTRS:
            attrs[key] = float(np.mean(summary[key]))
        attrs["filled_frames"] = int(filled)
        attrs.pop("dynmodel_warnings", None)
        if warnings:
            attrs["dynmodel_warnings"] = "\n".join(warnings)
        if edge_cost.dims != (D.SEQUENCE, D.PEER):  # a sparse graph's edge list, once
            edges = _fixed_strings(edge_cost.to_dataset(name="sparse_edge_cost"), width)
            edges.to_zarr(tmp, mode="a", zarr_format=2, consolidated=False)
        import zarr

        group = zarr.open_group(str(tmp), mode="r+", zarr_format=2)
        group.attrs.update({k: (v.item() if isinstance(v, np.generic) else v) for k, v in attrs.items()})
        zarr.consolidate_metadata(str(tmp))
        with xr.open_zarr(tmp) as written:
            validate(written, "aligned", where=str(path))
    return path
