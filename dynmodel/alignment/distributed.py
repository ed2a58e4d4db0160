"""All-pairs DTW on a dask cluster, for corpora one machine cannot align in time.

The pair set (the upper triangle of the ``n x n`` cost matrix) is cut into blocks, a block of
rows by a block of columns; each block is one ``dask.distributed`` task that runs the same
distance kernel as :func:`~dynmodel.alignment.pairwise.pairwise_costs` (through
:func:`~dynmodel.alignment.pairwise.pair_costs`: there is no second copy of the dynamic
programme), and the client gathers the blocks into the matrix as they finish. The results are
bitwise those of :func:`~dynmodel.alignment.pairwise.pairwise_costs`, ``weights="auto"`` included:
each pair's weights are estimated from the two sequences with the same integer seed wherever the
pair runs.

Where the sequences come from:

- arrays in memory (a list or a mapping): they are checked on the client, then scattered once to
  every worker as one object (``client.scatter(..., broadcast=True)``), from which each task
  takes its block's sequences (one future per sequence cost more to scatter than the DTW of 300
  sequences on 2 cores);
- a trajectories dataset opened lazily from a Zarr store (``dynmodel.io.store.open_dataset(path,
  load=False)``, or the store's path itself): each task reads its block's sequences from the
  store, so the corpus never sits in the client's memory (the workers must see the same path:
  one machine, or a shared file system). The store is checked against its schema once, on the
  client; a dataset changed after it was opened must be loaded (``ds.load()``) first, since the
  tasks read what is on disk;
- a trajectories dataset in memory: as arrays in memory, labelled as
  :func:`~dynmodel.alignment.labelled.pairwise_cost_matrix` labels them.

:func:`alignment_graph_distributed` builds the alignment graph of :mod:`dynmodel.alignment.graph`
from the cluster's cost matrix; the warping paths are computed (locally) only for the edges a
warp actually uses, so ``align_to_common_time_base(ds, graph=alignment_graph_distributed(ds))``
gives what ``align_to_common_time_base(ds)`` gives.

A cluster needs a client: ``Client(LocalCluster(n_workers=2, threads_per_worker=1))`` on one
machine, or ``Client("tcp://scheduler:8786")`` for a cluster started with ``dask scheduler`` and
``dask worker``.

Examples
--------
>>> import numpy as np
>>> from distributed import Client, LocalCluster
>>> from dynmodel.alignment import pairwise_costs, pairwise_costs_distributed
>>> rng = np.random.default_rng(0)
>>> seqs = [rng.normal(size=(n, 3)) for n in (20, 31, 25, 28, 22)]
>>> with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
...                   dashboard_address=None) as cluster, Client(cluster) as client:
...     costs = pairwise_costs_distributed(seqs, client, block_size=2, weights="auto", progress=False)
>>> np.array_equal(costs, pairwise_costs(seqs, weights="auto"))
True
"""

from __future__ import annotations

import math
import os

import numpy as np
import xarray as xr

from .. import __version__
from .. import _dims as D
from .._validation import check_names
from .pairwise import _as_list, edge_costs, pair_costs

__all__ = ["pairwise_costs_distributed", "alignment_graph_distributed", "default_block_size"]

_CLUSTER_HINT = ("start one first, e.g. `from distributed import Client, LocalCluster; "
                 "client = Client(LocalCluster(n_workers=2, threads_per_worker=1))` on this machine, "
                 "or `Client('tcp://scheduler:8786')` for a running cluster")


def _get_client(client):
    if client is not None:
        if not hasattr(client, "submit") or not hasattr(client, "scatter"):
            raise TypeError(f"'client' must be a distributed.Client, got {type(client).__name__}.")
        return client
    try:
        from distributed import get_client
    except ImportError as err:  # pragma: no cover - distributed is a dependency
        raise ImportError("pairwise_costs_distributed needs dask.distributed "
                          "(pip install 'dask[distributed]').") from err
    try:
        return get_client()
    except (ValueError, RuntimeError) as err:
        raise ValueError(f"'client' is None and there is no current dask client: pass client=, "
                         f"or {_CLUSTER_HINT}.") from err


def default_block_size(n: int, n_threads: int, max_block: int = 256) -> int:
    """Sequences per block: at least about four blocks per worker thread, at most ``max_block``.

    Examples
    --------
    >>> default_block_size(300, 2), default_block_size(10_000, 64)
    (75, 250)
    """
    if n < 1:
        return 1
    k = max(math.ceil(math.sqrt(8 * max(int(n_threads), 1))), math.ceil(n / max_block))  # k (k + 1) / 2 blocks
    return max(1, math.ceil(n / k))


def _spans(n: int, block_size: int) -> list[tuple[int, int]]:
    edges = list(range(0, n, block_size)) + [n]
    return list(zip(edges[:-1], edges[1:]))


def _block_pairs(rows, cols):
    """Index pairs of a block within ``members = rows + cols`` (``rows`` only on the diagonal)."""
    (r0, r1), (c0, c1) = rows, cols
    nr = r1 - r0
    if rows == cols:
        return np.array([(i, j) for i in range(nr) for j in range(i + 1, nr)], np.int64).reshape(-1, 2)
    return np.array([(i, nr + j) for i in range(nr) for j in range(c1 - c0)], np.int64).reshape(-1, 2)


def _members(rows, cols) -> list[int]:
    return list(range(*rows)) if rows == cols else list(range(*rows)) + list(range(*cols))


def _run_block(rows, cols, arrays, names, dtw_kwargs, no_path):
    """One task: the costs of a block of pairs, as ``(rows, cols, costs)``.

    ``no_path="inf"`` (the graph's rule): a pair left without a warping path has no edge (inf)."""
    pairs = _block_pairs(rows, cols)
    if no_path == "inf":
        return rows, cols, edge_costs(arrays, names, pairs, **dtw_kwargs)
    return rows, cols, pair_costs(arrays, names, pairs, no_path=no_path, **dtw_kwargs)


def _block_in_memory(rows, cols, arrays, idx, names, dtw_kwargs, no_path="raise"):
    return _run_block(rows, cols, [arrays[k] for k in idx], list(names), dtw_kwargs, no_path)


def _block_from_store(rows, cols, path, positions, names, var, modes, dtw_kwargs, no_path="raise"):
    """Read the block's sequences from the Zarr store (no dask inside the task), then run it.

    Each sequence is its valid slice, as ``labelled._sequence`` gives it (one array op for the
    block instead of one ``sel`` per sequence).
    """
    with xr.open_zarr(path, chunks=None) as store:
        keep = [v for v in (var, D.N_FRAMES) if v in store]
        sub = store[keep].isel({D.SEQUENCE: list(positions)}).load()
    da = sub[var] if modes is None else sub[var].sel({D.MODE: list(np.atleast_1d(modes))})
    values = np.asarray(da.transpose(D.SEQUENCE, D.FRAME, ...).values, dtype=np.float64)
    n_frames = sub[D.N_FRAMES].values if D.N_FRAMES in sub else np.full(len(names), values.shape[1])
    arrays = []
    for k, name in enumerate(names):
        n = int(n_frames[k])
        if n < 1:
            raise ValueError(f"sequence {name!r} is empty (n_frames = {n}).")
        arrays.append(values[k, :n])
    arrays, names = _as_list(arrays, names)
    return _run_block(rows, cols, arrays, names, dtw_kwargs, no_path)


def _check_layout(ds: xr.Dataset, var: str, modes) -> None:
    """The checks of ``labelled._sequence`` that need no data: the variable, its dims, the modes."""
    if var not in ds:
        raise ValueError(f"Invalid value for 'var': the dataset has no variable {var!r} "
                         f"(it has {list(ds.data_vars)}).")
    da = ds[var]
    if D.SEQUENCE not in da.dims or D.FRAME not in da.dims or da.ndim not in (2, 3):
        raise ValueError(
            f"variable {var!r} has dims {da.dims}; expected ({D.SEQUENCE!r}, {D.FRAME!r}[, {D.MODE!r}])."
        )
    if modes is not None:
        if D.MODE not in da.dims:
            raise ValueError(f"'modes' given but variable {var!r} has no {D.MODE!r} dim.")
        have = ds[D.MODE].values.tolist() if D.MODE in ds.coords else list(range(da.sizes[D.MODE]))
        missing = [m for m in np.atleast_1d(modes).tolist() if m not in have]
        if missing:
            raise ValueError(f"Invalid value for 'modes': the dataset has modes {have}, got {missing}.")


def _check_seed(dtw_kwargs):
    weights = dtw_kwargs.get("weights")
    if isinstance(weights, str) and dtw_kwargs.get("weights_method", "permutation") == "permutation":
        seed = dtw_kwargs.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise ValueError(
                "Invalid value for 'seed': weights='auto' on a cluster needs an integer seed (each pair's "
                f"weights are drawn with it wherever the pair runs), got {seed!r}."
            )


def _zarr_source(ds: xr.Dataset, var: str):
    source = ds.encoding.get("source")
    if source and str(source).rstrip("/").endswith(".zarr") and var in ds and ds[var].chunks is not None:
        return str(source)
    return None


def _block_matrix(rows, cols, costs) -> np.ndarray:
    """A block's costs as its ``(rows, cols)`` sub-matrix (symmetric, zero diagonal, on the diagonal)."""
    (r0, r1), (c0, c1) = rows, cols
    if rows != cols:
        return np.asarray(costs, dtype=np.float64).reshape(r1 - r0, c1 - c0)
    block = np.zeros((r1 - r0, r1 - r0))
    pairs = _block_pairs(rows, cols)
    block[pairs[:, 0], pairs[:, 1]] = costs
    block[pairs[:, 1], pairs[:, 0]] = costs
    return block


def _costs(client, run, spans, progress, n, write=None):
    """Submit one task per block, gather the blocks as they finish (tqdm bar), fill the matrix.

    ``write(rows, cols, block)`` receives each block instead (the matrix is then not built).
    """
    from distributed import as_completed
    from tqdm.auto import tqdm

    blocks = [(rows, cols) for k, rows in enumerate(spans) for cols in spans[k:]]
    # the biggest blocks first, so that the small diagonal ones fill the gaps at the end
    blocks.sort(key=lambda b: -len(_block_pairs(*b)))
    futures = [run(rows, cols) for rows, cols in blocks]
    out = np.zeros((n, n)) if write is None else None
    bar = tqdm(total=len(futures), desc="DTW blocks", unit="block", disable=not progress)
    try:
        for future in as_completed(futures, loop=client.loop):
            rows, cols, costs = future.result()
            block = _block_matrix(rows, cols, costs)
            if write is not None:
                write(rows, cols, block)
            else:
                out[slice(*rows), slice(*cols)] = block
                out[slice(*cols), slice(*rows)] = block.T
            future.release()
            bar.update()
    except BaseException:
        client.cancel([f for f in futures if not f.done()])
        raise
    finally:
        bar.close()
    return out


def _zarr_writer(path, names, block_size, name, attrs):
    """An atomic Zarr store of the ``(sequence, peer)`` matrix, chunks of one block, filled block by block."""
    import dask.array as da
    import zarr

    from ..io.store import atomic_path

    n = len(names)
    context = atomic_path(path, directory=True)
    tmp = context.__enter__()
    try:
        lazy = da.zeros((n, n), chunks=(block_size, block_size))
        ds = xr.Dataset({name: ((D.SEQUENCE, D.PEER), lazy, attrs)}, coords={D.SEQUENCE: names, D.PEER: names})
        ds.to_zarr(tmp, mode="w", zarr_format=2, consolidated=True, compute=False)  # metadata and labels only
        array = zarr.open_group(str(tmp), mode="r+", zarr_format=2)[name]
    except BaseException as err:
        context.__exit__(type(err), err, err.__traceback__)
        raise

    def write(rows, cols, block):
        array[slice(*rows), slice(*cols)] = block
        if rows != cols:
            array[slice(*cols), slice(*rows)] = block.T

    return context, write


def _block_size(client, n, block_size):
    if block_size is None:
        return default_block_size(n, sum(client.nthreads().values()) or 1)
    if isinstance(block_size, bool) or not isinstance(block_size, (int, np.integer)) or block_size < 1:
        raise ValueError(f"Invalid value for 'block_size': allowed are positive integers, got {block_size!r}.")
    return int(block_size)


def _matrix_in_memory(client, arrays, names, spans, progress, dtw_kwargs, no_path="raise", write=None):
    n = len(arrays)
    # once, as one object held by every worker (a task takes its block's sequences from it), under
    # a key of this call (hash=False: a later call with the same arrays must not share it)
    [scattered] = client.scatter([list(arrays)], broadcast=True, hash=False)

    def run(rows, cols):
        idx = _members(rows, cols)
        return client.submit(_block_in_memory, rows, cols, scattered, idx, [names[k] for k in idx],
                             dtw_kwargs, no_path, pure=False)

    try:
        return _costs(client, run, spans, progress, n, write)
    finally:
        client.cancel([scattered])


def _label_attrs(var, dtw_kwargs) -> dict:
    attrs = {k: (v if isinstance(v, (str, int, float)) else str(v)) for k, v in dtw_kwargs.items()}
    return {"variable": var, "dynmodel_version": __version__, **attrs}


def _labelled(costs, names, name, attrs):
    return xr.DataArray(costs, dims=(D.SEQUENCE, D.PEER), coords={D.SEQUENCE: names, D.PEER: names},
                        name=name, attrs=attrs)


def _gather(compute, names, block_size, out, name, attrs):
    """``compute(write)`` into memory (``out=None``) or, block by block, into the Zarr store ``out``."""
    if out is None:
        return compute(None)
    path = os.fspath(out)
    if not path.rstrip("/").endswith(".zarr"):
        raise ValueError(f"Invalid value for 'out': the path of a '.zarr' store, got {path!r}.")
    context, write = _zarr_writer(path, names, block_size, name, attrs)
    try:
        compute(write)
    except BaseException as err:
        context.__exit__(type(err), err, err.__traceback__)  # no half-written store left
        raise
    context.__exit__(None, None, None)
    return xr.open_zarr(path)[name]


def pairwise_costs_distributed(sequences, client=None, *, block_size=None, progress=True, names=None,
                               var="trajectory", modes=None, subset=None, normalized=False, n_jobs=1,
                               out=None, **dtw_kwargs):
    """All-pairs DTW costs computed on a dask cluster, block by block.

    Parameters
    ----------
    sequences : list of array_like (n_frames, n_features), mapping name -> array, trajectories dataset, or path
        Arrays as for :func:`~dynmodel.alignment.pairwise.pairwise_costs`; or a trajectories dataset
        (in memory, or opened lazily from a ``.zarr`` store, whose blocks the tasks then read
        from the store), or the path of such a store.
    client : distributed.Client, optional
        Default: the current client (``distributed.get_client()``); without one, a ValueError
        says how to start one.
    block_size : int, optional
        Sequences per block of rows (and of columns); a task aligns ``block_size**2`` pairs (half
        as many on the diagonal). Default: :func:`default_block_size` for the cluster's threads.
    progress : bool
        Show a tqdm bar over the finished blocks (default).
    names : list of str, optional
        Names of the arrays in error messages (as in ``pairwise_costs``).
    var, modes, subset
        For a dataset: the variable, the modes to align on and a subset of the sequences (by
        name), as ``var``, ``modes`` and ``sequences`` of
        :func:`~dynmodel.alignment.labelled.pairwise_cost_matrix`.
    normalized : bool
        ``cost / (M + N)`` instead of the total cost.
    n_jobs : int
        Threads of the kernel within one task (default 1: the cluster's threads are the
        parallelism).
    out : path-like, optional
        A ``.zarr`` store to write the matrix into, block by block as the blocks finish (chunks
        of one block), for matrices larger than the client's memory (50 000 sequences: 20 GB).
        Written atomically (``dynmodel.io.store.atomic_path``); the matrix is returned lazily
        from it.
    **dtw_kwargs
        ``weights``, ``metric``, ``step_pattern``, ``window``, ``window_size``,
        ``weights_method``, ``seed`` as in :func:`~dynmodel.alignment.pairwise.pairwise_costs`
        (same defaults). ``weights="auto"`` needs an integer ``seed``.

    Returns
    -------
    ndarray (n, n) or xarray.DataArray (sequence, peer)
        Equal, bit for bit, to ``pairwise_costs`` (arrays) or ``pairwise_cost_matrix`` (a
        dataset, returned labelled as it does); with ``out``, a lazy ``(sequence, peer)``
        DataArray read from the store (labelled by ``names`` for arrays).

    Raises
    ------
    ValueError
        No client; a bad ``block_size``; a non-integer seed with ``weights="auto"``; and as
        ``pairwise_costs``, naming the sequence (e.g. one with NaN) or the pair at fault, also
        when the fault is found by a worker reading a store.

    Examples
    --------
    >>> import numpy as np
    >>> from distributed import Client, LocalCluster
    >>> from dynmodel import datasets
    >>> t = np.linspace(0, 1, 40)
    >>> ds = datasets.trajectories_dataset({"s1": np.sin(6 * t)[:, None], "s2": np.sin(6 * t[:30] ** 1.2)[:, None],
    ...                                     "s3": np.cos(5 * t)[:, None]}, fps=25.0)
    >>> with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
    ...                   dashboard_address=None) as cluster, Client(cluster) as client:
    ...     cm = pairwise_costs_distributed(ds, client, weights="auto", progress=False)
    >>> cm.dims, cm.sizes["sequence"]
    (('sequence', 'peer'), 3)
    """
    client = _get_client(client)
    _check_seed(dtw_kwargs)
    kernel_kwargs = {**dtw_kwargs, "normalized": normalized, "n_jobs": n_jobs}
    name = "normalized_cost" if normalized else "cost"
    if isinstance(sequences, (str, os.PathLike)):
        from ..io import store

        path = os.fspath(sequences)
        if not path.rstrip("/").endswith(".zarr"):
            raise ValueError(f"Invalid value for 'sequences': a path must name a '.zarr' store, got {path!r}.")
        sequences = store.open_dataset(path, kind="trajectories", load=False)
    if not isinstance(sequences, xr.Dataset):
        arrays, names = _as_list(sequences, names)  # checked here: the error names the sequence
        size = _block_size(client, len(arrays), block_size)
        costs = _gather(lambda write: _matrix_in_memory(client, arrays, names, _spans(len(arrays), size), progress,
                                                        kernel_kwargs, write=write),
                        names, size, out, name, _label_attrs(var, dtw_kwargs))
        return costs

    from .labelled import _sequence

    ds = sequences
    all_names = [str(v) for v in ds[D.SEQUENCE].values]
    seq_names = all_names if subset is None else [str(s) for s in subset]
    check_names("subset", seq_names, all_names)
    source = _zarr_source(ds, var)
    if source is None:  # in memory: as pairwise_cost_matrix
        arrays, seq_names = _as_list([_sequence(ds, s, var, modes) for s in seq_names], seq_names)
        size = _block_size(client, len(arrays), block_size)
        costs = _gather(lambda write: _matrix_in_memory(client, arrays, seq_names, _spans(len(arrays), size),
                                                        progress, kernel_kwargs, write=write),
                        seq_names, size, out, name, _label_attrs(var, dtw_kwargs))
        return costs if out is not None else _labelled(costs, seq_names, name, _label_attrs(var, dtw_kwargs))

    _check_layout(ds, var, modes)  # here, without reading the data; the tasks check the values
    where = {name: k for k, name in enumerate(all_names)}
    n = len(seq_names)
    size = _block_size(client, n, block_size)

    def run(rows, cols):
        idx = _members(rows, cols)
        block = [seq_names[k] for k in idx]
        return client.submit(_block_from_store, rows, cols, source, [where[b] for b in block], block, var,
                             modes, kernel_kwargs, pure=False)

    costs = _gather(lambda write: _costs(client, run, _spans(n, size), progress, n, write),
                    seq_names, size, out, name, _label_attrs(var, dtw_kwargs))
    return costs if out is not None else _labelled(costs, seq_names, name, _label_attrs(var, dtw_kwargs))


def _index_pairs(pairs, names) -> np.ndarray:
    """Name pairs as sorted, distinct index pairs ``i < j`` (as ``alignment_graph`` reads them)."""
    where = {name: k for k, name in enumerate(names)}
    out = set()
    for a, b in pairs:
        if a not in where or b not in where:
            raise ValueError(f"Invalid pair ({a!r}, {b!r}) in 'pairs': names allowed are {names}.")
        if a != b:
            out.add((min(where[a], where[b]), max(where[a], where[b])))
    return np.array(sorted(out), np.int64).reshape(-1, 2)


def _pairs_task(arrays, pairs, dtw_kwargs):
    """One task of a sparse graph: the edge costs of a chunk of index pairs of ``arrays``."""
    members, local = np.unique(pairs, return_inverse=True)
    names = [f"sequence {k}" for k in members.tolist()]
    return edge_costs([arrays[k] for k in members.tolist()], names, local.reshape(-1, 2), **dtw_kwargs)


def _pairs_on_cluster(client, arrays, names, index, progress, dtw_kwargs, chunk=None):
    """The edge costs of the index pairs, in chunks of pairs, one task each (same kernel, same bits)."""
    from distributed import as_completed
    from tqdm.auto import tqdm

    if not len(index):
        return np.zeros(0)
    threads = sum(client.nthreads().values()) or 1
    chunk = chunk or int(min(4096, max(64, math.ceil(len(index) / (8 * threads)))))
    # names and pairs checked here (errors name the sequence); the tasks see the checked arrays
    edge_costs(arrays, names, np.zeros((0, 2), np.int64), **dtw_kwargs)
    [scattered] = client.scatter([list(arrays)], broadcast=True, hash=False)
    starts = list(range(0, len(index), chunk))
    futures = {client.submit(_pairs_task, scattered, index[k:k + chunk], dtw_kwargs, pure=False): k for k in starts}
    out = np.empty(len(index))
    bar = tqdm(total=len(futures), desc="DTW edges", unit="chunk", disable=not progress)
    try:
        for future in as_completed(list(futures), loop=client.loop):
            k = futures[future]
            out[k:k + chunk] = future.result()
            future.release()
            bar.update()
    except BaseException:
        client.cancel([f for f in futures if not f.done()])
        raise
    finally:
        bar.close()
        client.cancel([scattered])
    return out


def alignment_graph_distributed(sequences, client=None, weights="auto", normalized: bool = False,
                                step_pattern: str = "symmetric1", *, block_size=None, progress=True,
                                **dtw_kwargs):
    """The alignment graph (:func:`~dynmodel.alignment.graph.alignment_graph`) with its costs from a cluster.

    The edge costs (all pairs) are computed on the cluster by the distance kernel; the warping
    path of an edge is computed, on the client, only when a warp uses it (a shortest-path tree
    uses ``n - 1`` of the ``n (n - 1) / 2`` edges). Pass the graph to
    :func:`~dynmodel.alignment.common.align_to_common_time_base` (``graph=``) or use it with
    :func:`~dynmodel.alignment.graph.shortest_path` and :func:`~dynmodel.alignment.graph.warp_along_path`:
    costs, paths and warps are those of the local graph.

    Parameters
    ----------
    sequences : mapping of str to ndarray (frame, mode), or a trajectories dataset
        As for ``alignment_graph`` (missing frames of a dataset are filled the same way).
    client, block_size, progress
        As in :func:`pairwise_costs_distributed`.
    weights, normalized, step_pattern, **dtw_kwargs
        As in ``alignment_graph`` (``weights="auto"`` needs an integer ``seed``), ``pairs``
        included (a sparse graph, e.g. from
        :func:`~dynmodel.alignment.sparse.nearest_neighbour_pairs`: the pairs run in chunks, one
        task each). Pairs left without a warping path get no edge and are listed in
        ``parameters["unaligned_pairs"]``.

    Returns
    -------
    AlignmentGraph

    Examples
    --------
    >>> import numpy as np
    >>> from distributed import Client, LocalCluster
    >>> from dynmodel.alignment.graph import alignment_graph, path_text, shortest_path
    >>> t = np.linspace(0, 1, 30)[:, None]
    >>> seqs = {"a": np.sin(6 * t), "b": 2 * np.sin(6 * t**1.3), "c": 4 * np.sin(6 * t**1.6)}
    >>> with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
    ...                   dashboard_address=None) as cluster, Client(cluster) as client:
    ...     g = alignment_graph_distributed(seqs, client, weights=(1, 0, 0), progress=False)
    >>> local = alignment_graph(seqs, weights=(1, 0, 0))
    >>> path_text(shortest_path(g, "c", "a")), np.array_equal(g.cost, local.cost)
    ('c → b → a', True)
    """
    from .graph import AlignmentGraph, PathsOnDemand, _as_sequences

    if normalized and step_pattern == "symmetric1":
        raise ValueError("normalized=True needs a step pattern with a length-normalised cost "
                         "('symmetric2', 'symmetricP1'); got step_pattern='symmetric1'.")
    if "n_jobs" in dtw_kwargs:
        raise TypeError("alignment_graph_distributed takes no 'n_jobs': the cluster's threads are the parallelism.")
    pairs = dtw_kwargs.pop("pairs", None)
    client = _get_client(client)
    kw = {"weights": weights, "step_pattern": step_pattern, **dtw_kwargs}
    _check_seed(kw)
    seqs = _as_sequences(sequences)
    names = list(seqs)
    arrays, names = _as_list([seqs[name] for name in names], names)
    n = len(names)
    kernel_kwargs = {**kw, "normalized": normalized, "n_jobs": 1}
    if pairs is None:
        spans = _spans(len(arrays), _block_size(client, len(arrays), block_size))
        cost = _matrix_in_memory(client, arrays, names, spans, progress, kernel_kwargs, no_path="inf")
        unaligned = [(names[i], names[j]) for i in range(n) for j in range(i + 1, n) if not np.isfinite(cost[i, j])]
    else:
        index = _index_pairs(pairs, names)
        chunk = None if block_size is None else _block_size(client, n, block_size)
        costs = _pairs_on_cluster(client, arrays, names, index, progress, kernel_kwargs, chunk)
        cost = np.full((n, n), np.inf)
        np.fill_diagonal(cost, 0.0)
        cost[index[:, 0], index[:, 1]] = costs
        cost[index[:, 1], index[:, 0]] = costs
        unaligned = [(names[i], names[j]) for i, j in index[~np.isfinite(costs)].tolist()]
    params = {"weights": weights if isinstance(weights, str) else tuple(float(w) for w in weights),
              "step_pattern": step_pattern, **dtw_kwargs, "unaligned_pairs": unaligned}
    results = PathsOnDemand(arrays, names, cost, kw)
    return AlignmentGraph(names, [len(a) for a in arrays], cost, results, bool(normalized), params)
