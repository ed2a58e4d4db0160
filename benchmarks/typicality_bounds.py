"""What no typicality test can do: the two bounds behind issue #18's heavy-tail target.

1. **Contamination** (any test that treats the sequences alike, any n). Let each of n speakers
   independently, with probability ``eps``, carry the shift of a planted outlier; the speakers
   are then independent draws from one distribution (a homogeneous, heavy-tailed mixture). With
   exactly one shifted speaker, the population is the planted case with the outlier at a random
   index, so a test that finds the planted outlier with probability ``power`` flags this
   homogeneous population with probability at least ``P(exactly one) * power``, where
   ``P(exactly one) = n eps (1 - eps)^(n - 1)``, largest at ``eps = 1/n``: ``(1 - 1/n)^(n-1) >=
   1/e``. The script prints the family-wise rate that the power asked (70 % timing, 80 %
   amplitude) forces, and the most power a 7 % family-wise rate allows.
2. **Student t speakers** (``simulate_aligned(tails=3)``: each of the 7 coefficients Student t
   with 3 df, unit variance). A test that knew every speaker's true coefficients and flagged the
   ones farthest from the centre (their norm, the simulation's own measure of atypicality) would
   need the 93rd percentile of a t3 population's largest norm as its threshold to keep a 7 %
   family-wise rate. The script prints that threshold and the share of 5 SD planted outliers
   (``plant=(k, part, 5)``: 5 SD added to each coefficient of the part) beyond it.

3. **Tests valid under Student t speakers, given the true coefficients.** The oracle above knew
   the coefficients' scale; a real test does not, and must measure each speaker against the
   others. Here each speaker's true coefficients are judged against the other ``n - 1``
   speakers' (leave-one-out, as dynmodel does): by the Mahalanobis distance in their sample
   covariance, by the distance in their per-coefficient standard deviations, or in their median
   absolute deviations; each with a null simulated from Gaussian or from t3 speakers (the
   statistic's own distribution, so it is exact for that population), Bonferroni at 5 %. A
   fourth statistic drops the two largest of the per-coefficient terms ("trimmed"): it asks that
   a speaker be far in at least three coefficients, which only a population whose coefficients
   are heavy-tailed *independently* (as the simulation's are) makes rare; it needs the
   coefficients on their true axes, and seen through the alignment a t3 population's far-out
   speakers are far in several modes at once (part 4). A last rule looks at the *others'*
   tails (``tails="auto"``'s idea, on the truth): the t3 null where the others' pooled kurtosis
   is high, the Gaussian one elsewhere. With 29 others it has both the rate and the power;
   with 10 it has not (``benchmarks/README.md``, round nine).

4. **The pipeline's own statistics, calibrated by an oracle** (``--pipeline T P``: ``T`` t3
   populations of 11 and ``P`` planted populations per part, through ``dm.align`` and the
   leave-one-out re-alignment). Each statistic's threshold is the 93rd percentile of its largest
   value in the t3 populations themselves (a calibration no user has), and the share of 5 SD
   planted outliers of Gaussian populations beyond it is the most any test built on that
   statistic could find at a 7 % rate under t3. The statistics: the distance ``D²``, the same
   with its two largest mode terms dropped ("trimmed", part 3's statistic on the model's modes),
   the studentized residual ``Q/Q̄``, and the share of ``D²`` in the largest mode.

Parts 1 and 2 are exact or Monte Carlo with a fixed seed (seconds); part 3 takes about a minute,
part 4 about half a second per population.

Run:  python benchmarks/typicality_bounds.py [--populations 200000] [--null-populations 20000]
          [--test-populations 2000] [--seed 1] [--pipeline 400 140]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
import pandas as pd

#: the power issue #18 asks against a 5 SD outlier (timing, amplitude) and the family-wise rate
POWER_ASKED = {"timing": 0.70, "amplitude": 0.80}
FWER_ASKED = 0.07


def exactly_one(n: int, eps: float | None = None) -> float:
    """Probability that exactly one of ``n`` speakers is contaminated at rate ``eps`` (default 1/n).

    Examples
    --------
    >>> round(exactly_one(11), 3), round(exactly_one(30), 3)
    (0.386, 0.374)
    """
    eps = 1.0 / n if eps is None else eps
    return n * eps * (1.0 - eps) ** (n - 1)


def contamination_bounds(sizes=(11, 30)) -> pd.DataFrame:
    """Family-wise rate forced by the power asked, and the power allowed by a 7 % rate."""
    rows = []
    for n in sizes:
        one = exactly_one(n)
        rows.append({"sequences": n, "P(exactly one contaminated), rate 1/n": one,
                     **{f"family-wise forced by {100 * p:.0f} % {part} power (%)": 100 * one * p
                        for part, p in POWER_ASKED.items()},
                     "most power with family-wise 7 % (%)": 100 * min(1.0, FWER_ASKED / one)})
    return pd.DataFrame(rows)


def _coefficients(rng, shape, tails):
    """Speakers' 7 unit-variance coefficients (3 timing, speed, 3 amplitude, as
    ``simulate_aligned`` draws them): normal, or Student t with ``tails`` df."""
    if tails is None:
        return rng.normal(size=shape + (7,))
    return rng.standard_t(tails, size=shape + (7,)) * np.sqrt((tails - 2) / tails)


def _planted(rng, populations, n, part):
    """Gaussian populations whose speaker 0 has 5 SD added to each coefficient of ``part``
    (``simulate_aligned(plant=(0, part, 5))``): ``(populations, n, 7)``."""
    z = _coefficients(rng, (populations, n), None)
    cols = slice(0, 3) if part == "timing" else slice(4, 7)
    z[:, 0, cols] += 5.0 * np.sign(z[:, 0, cols] + 1e-12)
    return z


def _bonferroni_threshold(rng, null_populations, n, tails, statistic):
    """The leave-one-out statistic's critical value at Bonferroni 5 % (p <= 0.05 / n), from its
    null simulated with ``tails`` (exact for that population, up to Monte Carlo error)."""
    null = np.sort(_loo_statistic(_coefficients(rng, (null_populations, n), tails), statistic).ravel())
    return null[int(np.ceil((1 - 0.05 / n) * len(null))) - 1]


def t_bounds(populations: int, seed: int, sizes=(11, 30), tails: float = 3.0) -> pd.DataFrame:
    """The norm oracle under Student t speakers: its 7 % threshold and its power at 5 SD."""
    rng = np.random.default_rng(seed)
    rows = []
    for n in sizes:
        largest = np.sqrt((_coefficients(rng, (populations, n), tails) ** 2).sum(-1)).max(1)
        threshold = float(np.quantile(largest, 1 - FWER_ASKED))
        gauss = np.sqrt((_coefficients(rng, (populations // 10, n), None) ** 2).sum(-1)).max(1)
        row = {"sequences": n, f"t{tails:g} populations": populations,
               "threshold for 7 % family-wise (SD)": threshold,
               "Gaussian populations' threshold (SD)": float(np.quantile(gauss, 1 - FWER_ASKED))}
        for part in ("timing", "amplitude"):
            norm = np.sqrt((_planted(rng, populations, 1, part)[:, 0] ** 2).sum(-1))  # the planted speaker
            row[f"5 SD {part} plant: median norm (SD)"] = float(np.median(norm))
            row[f"5 SD {part} plant beyond it (%)"] = 100 * float((norm > threshold).mean())
        rows.append(row)
    return pd.DataFrame(rows)


def _loo_terms(x):
    """Per-coefficient squared standardized differences of each speaker from the others' mean, in
    the others' standard deviations: ``(R, n, d)`` -> ``(R, n, d)``."""
    n = x.shape[1]
    s1, s2 = x.sum(1, keepdims=True), (x ** 2).sum(1, keepdims=True)
    mean = (s1 - x) / (n - 1)
    var = (s2 - x ** 2 - (n - 1) * mean ** 2) / (n - 2)
    return (x - mean) ** 2 / var


def _loo_statistic(x, statistic):
    """Each speaker's leave-one-out statistic against the others: ``(R, n, d)`` -> ``(R, n)``."""
    if statistic == "diagonal":
        return _loo_terms(x).sum(-1)
    if statistic == "trimmed":
        return np.sort(_loo_terms(x), -1)[..., :-2].sum(-1)
    n = x.shape[1]
    out = np.empty(x.shape[:2])
    for k in range(n):
        others = np.delete(x, k, 1)
        if statistic == "covariance":
            centred = others - others.mean(1, keepdims=True)
            cov = np.einsum("rni,rnj->rij", centred, centred) / (n - 2)
            y = x[:, k] - others.mean(1)
            out[:, k] = np.einsum("ri,ri->r", y, np.linalg.solve(cov, y[..., None])[..., 0])
        elif statistic == "MAD":
            med = np.median(others, 1)
            scale = np.median(np.abs(others - med[:, None]), 1) / 0.6745
            out[:, k] = (((x[:, k] - med) / scale) ** 2).sum(-1)
        else:
            raise ValueError(statistic)
    return out


def _others_kurtosis(x):
    """Each speaker's others' pooled kurtosis (each coefficient standardized by the others' mean
    and SD): ``(R, n, d)`` -> ``(R, n)``; 3 for normal coefficients, more for heavy tails."""
    out = np.empty(x.shape[:2])
    for k in range(x.shape[1]):
        others = np.delete(x, k, 1)
        z = (others - others.mean(1, keepdims=True)) / others.std(1, ddof=1, keepdims=True)
        out[:, k] = (z ** 4).mean((1, 2))
    return out


def adaptive_tests(null_populations: int, populations: int, seed: int, sizes=(11, 30), tails: float = 3.0,
                   levels=(0.1, 0.3)) -> pd.DataFrame:
    """Part 3, a test that looks at the others' tails (``tails="auto"``'s rule on the truth): the
    distance in the others' standard deviations, judged by the t3 null where the others' pooled
    kurtosis is above its ``1 - level`` quantile for Gaussian others, by the Gaussian null elsewhere."""
    rng = np.random.default_rng(seed + 1)
    rows = []
    for n in sizes:
        crit = {null_tails: _bonferroni_threshold(rng, null_populations, n, null_tails, "diagonal")
                for null_tails in (None, tails)}
        gaussian_kurtosis = _others_kurtosis(_coefficients(rng, (null_populations // 5, n), None))[:, 0]
        data = {"Gaussian": _coefficients(rng, (populations, n), None),
                f"t{tails:g}": _coefficients(rng, (populations, n), tails),
                **{part: _planted(rng, populations, n, part) for part in ("timing", "amplitude")}}
        stats = {key: (_loo_statistic(x, "diagonal"), _others_kurtosis(x)) for key, x in data.items()}
        for level in levels:
            threshold = np.quantile(gaussian_kurtosis, 1 - level)
            flags = {key: s > np.where(k > threshold, crit[tails], crit[None]) for key, (s, k) in stats.items()}
            rows.append({"sequences": n, "statistic": f"standard deviations, null by the others' kurtosis ({100 * level:g} % test)",
                         "null": "either",
                         **{f"family-wise, {key} populations (%)": 100 * float(flags[key].any(1).mean())
                            for key in ("Gaussian", f"t{tails:g}")},
                         **{f"5 SD {part} plant flagged (%)": 100 * float(flags[part][:, 0].mean())
                            for part in ("timing", "amplitude")}})
    return pd.DataFrame(rows)


def valid_tests(null_populations: int, populations: int, seed: int, sizes=(11, 30), tails: float = 3.0,
                statistics=("covariance", "diagonal", "MAD", "trimmed")) -> pd.DataFrame:
    """Family-wise rates and power of leave-one-out tests on the true coefficients (part 3)."""
    rng = np.random.default_rng(seed)
    rows = []
    for n in sizes:
        data = {"Gaussian": _coefficients(rng, (populations, n), None),
                f"t{tails:g}": _coefficients(rng, (populations, n), tails),
                **{part: _planted(rng, populations, n, part) for part in ("timing", "amplitude")}}
        for statistic in statistics:
            observed = {key: _loo_statistic(x, statistic) for key, x in data.items()}
            for null_tails in (None, tails):
                crit = _bonferroni_threshold(rng, null_populations, n, null_tails, statistic)
                row = {"sequences": n, "statistic": statistic,
                       "null": "Gaussian" if null_tails is None else f"t{null_tails:g}"}
                for key in ("Gaussian", f"t{tails:g}"):
                    row[f"family-wise, {key} populations (%)"] = 100 * float((observed[key] > crit).any(1).mean())
                for part in ("timing", "amplitude"):
                    row[f"5 SD {part} plant flagged (%)"] = 100 * float((observed[part][:, 0] > crit).mean())
                rows.append(row)
    return pd.DataFrame(rows)


def pipeline_statistics(n_sequences, seed, tails=None, plant=None):
    """Each member's leave-one-out ``D²`` split by mode and its studentized residual, as
    ``dm.fit_dynamics`` judges it (the first re-alignment, the default model): a DataFrame."""
    import dynmodel as dm
    from dynmodel.dynamics import DynamicsModel, simulate_aligned
    from dynmodel.exceptions import QualityWarning
    from dynmodel.dynamics.typicality import (MAX_MODES, REALIGN_STEP_PATTERN, _judged, _residual_level,
                                              _span)

    sim, trajectories = simulate_aligned(n_sequences=n_sequences, seed=seed, plant=plant, tails=tails)
    aligned = dm.align(trajectories, features="face", smoothing=0)
    with warnings.catch_warnings():  # the re-alignment's step-pattern fallback, as fit_dynamics takes it
        warnings.simplefilter("ignore", QualityWarning)
        everyone, judged = _judged(DynamicsModel(min_rate=0.45), aligned, True, REALIGN_STEP_PATTERN, None)
    q = int(min(DynamicsModel(min_rate=0.45).fit(everyone).n_modes_, MAX_MODES, n_sequences - 4))
    names = [str(s) for s in sim.sequence.values]
    rows = []
    for name, others, x_k, h_k, _quality in judged:
        loo = DynamicsModel(min_rate=0.45, n_modes=q).fit(others)
        f = loo._features(x_k[None], h_k[None])[0]
        xt, ht = loo._check_same_base(others)
        mu, coords, vt, _ = _span(loo._features(xt, ht))
        y, c = f - mu, vt @ (f - mu)
        centre = coords.mean(0)
        _, sv, basis = np.linalg.svd(coords - centre, full_matrices=False)
        z = basis[:q] @ (c - centre)
        terms = np.sort(z ** 2 / (sv[:q] ** 2 / (len(coords) - 1)))[::-1]
        residual = float(y @ y - (z ** 2).sum()) / float(_residual_level(coords[None], q)[0])
        rows.append({"seed": seed, "sequence": name, "planted": plant is not None and name == names[plant[0]],
                     "D2": terms.sum(), "trimmed D2": terms[2:].sum(), "largest mode's share": terms[0] / terms.sum(),
                     "studentized residual": residual})
    return pd.DataFrame(rows)


def pipeline_oracle(t_populations, planted_populations, n_sequences=11, first_seed=30000) -> pd.DataFrame:
    """Part 4: the share of planted outliers beyond each statistic's 7 % threshold under t3."""
    t3 = pd.concat([pipeline_statistics(n_sequences, first_seed + i, tails=3.0) for i in range(t_populations)])
    plants = {part: pd.concat([pipeline_statistics(n_sequences, first_seed + 1000 * (j + 1) + i, plant=(0, part, 5.0))
                               for i in range(planted_populations)]).query("planted")
              for j, part in enumerate(("timing", "amplitude"))}
    rows = []
    for stat in ("D2", "trimmed D2", "studentized residual"):
        threshold = float(np.quantile(t3.groupby("seed")[stat].max(), 1 - FWER_ASKED))
        rows.append({"statistic": stat, "threshold (93 % of the t3 populations' largest)": threshold,
                     **{f"5 SD {part} plant beyond it (%)": 100 * float((p[stat] > threshold).mean())
                        for part, p in plants.items()}})
    flagged = t3.loc[t3.groupby("seed")["D2"].idxmax()]
    share = pd.DataFrame([{"statistic": "largest mode's share of D2 (median)",
                           "t3 populations' farthest member": float(flagged["largest mode's share"].median()),
                           **{f"5 SD {part} plant": float(p["largest mode's share"].median())
                              for part, p in plants.items()}}])
    return pd.concat([pd.DataFrame(rows), share], ignore_index=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--populations", type=int, default=200_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--null-populations", type=int, default=20_000, help="part 3: populations in each null")
    ap.add_argument("--test-populations", type=int, default=2_000, help="part 3: populations per case")
    ap.add_argument("--pipeline", type=int, nargs=2, default=(0, 0), metavar=("T", "P"),
                    help="part 4: T t3 populations of 11 and P planted populations per part (0 0: skip)")
    args = ap.parse_args(argv)
    pd.set_option("display.width", 200)
    print("1. Contamination at rate 1/n (any test that treats the sequences alike; exact)")
    print(contamination_bounds().T.to_string(header=False, float_format=lambda v: f"{v:.3g}"))
    print(f"\n2. Student t (df = 3) speakers, the norm oracle ({args.populations} populations, seed {args.seed})")
    print(t_bounds(args.populations, args.seed).T.to_string(header=False, float_format=lambda v: f"{v:.3g}"))
    print(f"\n3. Leave-one-out tests on the true coefficients, valid for the null's population "
          f"({args.null_populations} null populations, {args.test_populations} per case; Bonferroni at 5 %)")
    print(pd.concat([valid_tests(args.null_populations, args.test_populations, args.seed),
                     adaptive_tests(args.null_populations, args.test_populations, args.seed)]).to_string(
        index=False, float_format=lambda v: f"{v:.1f}"))
    if args.pipeline[0]:
        print(f"\n4. The pipeline's statistics, calibrated on {args.pipeline[0]} t3 populations of 11 themselves "
              f"({args.pipeline[1]} planted populations per part; seeds 30000+)")
        print(pipeline_oracle(*args.pipeline).to_string(index=False, float_format=lambda v: f"{v:.3g}"))


if __name__ == "__main__":
    main()
