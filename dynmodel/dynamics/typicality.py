"""How typical is each sequence's dynamics? Leave-one-out distances, residuals and p-values.

For sequence ``k`` the model is refitted **without** it (same hyperparameters, the same number
of modes ``q``), so a sequence never shapes the model that judges it. Two numbers describe how
far it lies from the others, in the refitted model's units:

- **distance**: the Mahalanobis distance ``D² = Σ_{j≤q} z_j² / λ_j`` in the kept modes;
- **residual**: ``Q = ‖f - Σ_{j≤q} z_j e_j‖²``, what the kept modes do not describe.

A sequence can be atypical in the way the others vary (a large distance) or in a way none of
them does (a large residual); the typicality p-value combines the two (min-P, item 11).

**Reference distribution.** With ten or so sequences and hundreds of features, the textbook
references are wrong. Hotelling's prediction form ``T² ~ q(n+1)(n-1)/(n(n-q)) F(q, n-q)``
assumes modes fixed in advance, but the kept modes are the directions in which the training
sequences happen to vary most: their sample variances are too large, so the F test hardly ever
flags; the trailing sample variances are too small, so Box's ``g·χ²_h`` for the residual flags
too often. A bootstrap from the training sequences' own (empirical) Gaussian inherits the same
bias. The null distribution is therefore simulated from a model of the population fitted
*honestly* to the training set, with the PCA refitted on every draw of ``n`` training
sequences plus one new, exactly as the statistic is computed (so the small number of
sequences and the choice of modes are accounted for). The model has two parts:

1. *shared variation* in the span of the training sequences, with the variance a new sequence
   has along each of their eigendirections, estimated by a leave-one-out inside the training
   set (:func:`_honest_variances`, a robust median so that one far sequence does not inflate
   them all);
2. *variation unique to each sequence*, outside the span of the others: a leave-one-out inside
   the training set gives its mean size ``θ₁`` and effective dimension ``h = θ₁²/θ₂``
   (``θ₂`` from cross products of the leave-one-out residual vectors), rescaled from ``n - 1``
   to ``n`` training sequences; it is simulated as independent normal variation of variance
   ``θ₁/h`` in ``h`` further dimensions. Each simulated training sequence carries its own, as
   real ones do, which is what makes their sample variances larger than a new sequence's.

**Two corrections make the null honest in the whole range, not just the tail** (measured by
``benchmarks/calibrate_typicality.py``; the numbers are in ``benchmarks/README.md``):

3. *the residual is studentized*. The raw residual was compared with a null whose overall size
   came from the estimates above, and that size was too large for ordinary sequences (and
   noisy: ten sequences estimate it): the residual p-values piled up near 1 (KS against the
   uniform ``p = 2e-54`` on 3,300 p-values) and so did the combined ones (``7e-11``). The
   residual is now measured relative to the training set's own *leave-one-out* residual level
   ``Q̄ = mean_i Q_i``, where ``Q_i`` is the residual of training sequence ``i`` against the
   ``q`` modes of the other ``n - 1`` (:func:`_residual_level`; the judged sequence takes no
   part in it). The ratio ``Q/Q̄`` is computed in the same way on every simulated draw (the
   level re-estimated from that draw's simulated training set), so the overall size of the
   simulated population cancels, as it already does in ``D²`` (studentized by the draw's own
   eigenvalues);
4. *the null's parameters carry their uncertainty* (:func:`_predictive_scales`). Each draw
   divides the estimated variances by a fresh draw of the known random factor of their
   estimator (a fiducial distribution of a scale), so the null is that of a population *given
   the estimates* rather than one equal to them; without this the tail was a little liberal.

The distance and the studentized residual each get a Monte Carlo p-value from the same draws,
``(1 + #{≥})/(B + 1)``. The **typicality p-value** combines them by *min-P* (the min-P of
Westfall & Young, 1993): the smaller of the two, judged against the distribution of the smaller
of each simulated draw's own two, so that either part alone can flag and the result is a
p-value (item 11 says why).

``benchmarks/calibrate_typicality.py`` measures all three references on simulated
populations (uniformity, false-flag rate, power against a planted atypical sequence).

**What the public path adds** (an audit of ``dm.align`` then ``fit_dynamics`` found the
reference never atypical, flags that followed alignment errors, and 20 % of homogeneous
populations with a flag):

5. *leave-one-out re-alignment* (``realign``, default when the dataset was made by ``dm.align``):
   each sequence is put on a common time base made without it (:mod:`dynmodel.dynamics.realign`),
   so the reference, too, is judged with its alignment errors like everyone else. The
   re-alignment takes the graph's shortest paths even when ``dm.align`` averaged the routes
   (``consensus=True``, its default): the consensus pulls every time map towards the group's and
   the null no longer matches. Measured on the public path
   (``benchmarks/calibrate_typicality.py``, Gaussian populations; consensus LOO against shortest
   paths): n = 11, rate at 0.05 8.2 % against 6.4 %, family-wise 13 % against 7 % (60
   populations); n = 30, 8.8 % against 6.2 %, family-wise 28 % against 13 % (40 populations);
6. *a rate floor* (``rate_floor=0.45``): where a DTW path freezes, the time map's rate collapses
   and its log dominates the distance; rates below the floor are floored before judging;
7. *the null checked against the data* (``null_scale="data"``): under homogeneity the
   sequences' own statistics are draws from the null; when their median lies above the null's,
   the null is widened by that factor (never narrowed);
8. *one null for the population*: the simulated population's parameters are the medians, over
   the leave-one-out sets, of each set's estimates (one far sequence barely moves them), and the
   ``n + 1`` rows' isotropic unique variation is drawn in ``n + 1`` dimensions with the same
   inner products (Bartlett), so 30 sequences take seconds rather than minutes;
9. *heavy tails* (``tails=ν``): for populations whose speakers are not Gaussian, each
   simulated speaker's effect along each shared direction is its own Student t (the normal
   draw scaled by ``sqrt((ν - 2)/χ²_ν)``, per coordinate; the unique variation stays
   Gaussian), and the null is checked against the members at the median only (its upper
   quantiles are what the tails are for). Round three scaled whole rows instead (a multivariate
   t): with ν = 5 it held the family-wise rate under t3 speakers but was conservative in the
   body (2.4 % at 0.05, n = 11) and found a 5 SD timing outlier in 12 % (n = 11) and 0 % (n =
   30). Per coordinate with ν = 3, on the same cached alignments: t3 populations of 11,
   family-wise 5.0 % and 5.3 % at 0.05 (60 populations); of 30, 2.0 % and 3.0 % (50); the 5 SD
   timing outlier of a Gaussian population flagged in 23 % (n = 11) and 8 % (n = 30), amplitude
   77 % (n = 11). On fresh seeds through the public path: t3, family-wise 7.0 % and 5.9 % at
   0.05 (n = 11, 100 populations), 1.7 % and 3.6 % (n = 30, 60); a 5 SD outlier of a Gaussian
   population, timing 17 % and 3 %, amplitude 65 % and 12 % (n = 11 and 30, 60 each). Round
   nine found it too light on more seeds: 9.0 % of 800 t3 populations of 11 (10.8 % of the 400
   on seeds 30000-30399). The honest variances (item 1) divided the median square by the
   normal's 0.455 under ``tails=ν`` too, but a unit-variance t3's median square is 0.195
   (:func:`_median_square`; its body is narrower), so the null gave the shared directions 0.43
   times the variation the data had. With the t's constant, and item 4's random factor drawn
   from t's: 6.3 % of those 400; on seeds never used before (40000+, planted 990000+) 5.3 %
   (3.1-8.5) of 300 t3 populations of 11 and 5.0 % (1.6-11.3) of 100 of 30, 4.1 % and 2.5 % of
   p-values at 0.05; Gaussian populations of 11, 0.0 % of 300 (0.6 % at 0.05); a 5 SD outlier
   of a Gaussian population, timing 20.0 % and 6.7 %, amplitude 45.0 % and 10.0 % (n = 11 and
   30, 60 each): it holds the rate and has little power (item 19 says why no test has both);
10. *the number of modes from the time maps that are judged*: ``q`` comes from a fit on all
    sequences re-aligned among themselves on shortest paths (the same graph and warps as the
    leave-one-out sets, :func:`dynmodel.dynamics.realign.realignments`), not from ``dm.align``'s
    consensus maps, which vary less (a model on them keeps 5 modes where the maps members are
    judged on keep 6-7). A timing outlier outside the kept modes shows only in the residual.
    Gaussian populations of 11, 5 SD timing outlier: flagged in 55 % of 60 populations with
    ``q`` from the consensus maps, 65 % with ``q`` from shortest paths;
11. *min-P instead of a sum*: the planted timing outlier that the kept modes miss has a residual
    p-value of 0.001 (the smallest 999 draws give) in the median, but the sum ``D²/med +
    (Q/Q̄)/med`` of round two diluted it with an ordinary distance, and Holm over 11 needs
    ``p ≤ 0.0045``. On the same alignments (60 populations with the outlier, 120 without;
    ``benchmarks/README.md``): the sum flagged it in 65 %, Fisher's combination in 48 %, min-P
    in 78 %; family-wise rate on homogeneous populations 6.7 %, 7.5 % and 5.0 %. Each part's
    null is widened by the data on its own (item 7);
12. *the null's tail checked too*: from 12 members the null of each part is also checked at the
    members' 75th percentile, from 30 at their 90th (quantiles at least three members lie
    above, so one atypical member cannot move them), and widened by the largest of the ratios.
    At n = 30 the median alone left the rate at 0.05 at 7.7 %; with the quantiles, 5.0 % (40
    populations). At n = 11 it changes nothing (there, the 90th percentile would cost timing
    power: 78 % -> 72 %).
13. *from 20 sequences, the members' own null* (``null_scale="members"``; from
    ``MEMBERS_NULL_FROM`` = 20 sequences the default's first null, item 16): with many members
    the simulated null's far tail was still too light (Gaussian populations of 30 through ``dm.align``: family-wise 17 % with
    "data"). The flagged members were among the population's most extreme in truth (true
    norm 2.6-5.1 SD, rank 1-3 of 30 in 13 of 17), with a residual p-value of 0.001 (the
    smallest 999 draws give), although their log residual lay a median of 3.2 SD above the
    others': the members' statistics spread wider than any simulated population (DTW errors
    grow with a member's distance from the rest). In log scale the members' statistics are
    close to normal, so each member is judged by the prediction interval of the *other*
    members' log statistics (Student's t, exact for a normal sample;
    :func:`_members_p_values`): the null then includes what the alignment does, and it needs no
    simulation. On the alignments it was chosen on (``benchmarks/typicality_null_tails.py
    --vary null_scale``): family-wise 17 % -> 8 % (Gaussian, n = 30, 100 populations), 12 % ->
    9 % at n = 20, timing power 82 % -> 73 % and 83 % -> 80 %; at n = 11 it would be worse
    than "data" (9.2 % against 5.0 %: with 10 others the members' statistics are too few and
    too dependent), hence the threshold. On fresh seeds through the public path: family-wise
    4.7 % at n = 20 and at n = 30 (150 populations each), 3.0 % at n = 100 (100); timing 5 SD
    80 %, 87 %, 80 % (``benchmarks/README.md``). It is Gaussian in log scale,
    so with ``tails=ν`` the simulated null is used. On populations that say a real GRID clip
    (``simulate_aligned(template=...)``) it held at n = 30 for lbbc2a (4 %) but not for bbaf2n
    (13 % of 300) or swiz3n (14 %), where the far-out members' log residual lay 3.5-5 SD above
    the others' (their alignment froze more): item 14;
14. *re-aligned with the step pattern* ``symmetricP1`` (``realign_step_pattern="auto"``, with
    either Gaussian null): its slope limit (between 1/2 and 2: no frame of one sequence is held
    over more than two of the other) stops a far-out member's path from freezing on the sharp
    movements the DTW misplaces, which the members' null read as atypicality and which hid
    timing outliers. Fresh seeds through the public path, populations of 30: family-wise bbaf2n
    9.0 % of 300 (was 13 %), swiz3n 6 % (14 %), lbbc2a 7 % (4 %), synthetic 5.3 % (4.7 %);
    timing 5 SD 90-100 % (was 87-97 %; amplitude 97-100 %); n = 20 6 % and 90 %, n = 100 4 %
    and 90 %. Populations of 11: family-wise 8.0 % of 300 fresh populations against 9.7 % with
    ``dm.align``'s step pattern (the same seeds; 7.5 % against 5.0 % on the 120 seeds the
    earlier settings were chosen on), timing 5 SD 93 % against 78 %. With ``tails=3`` it
    raised the family-wise rate (t3 populations of 11: 7 % -> 11 %), so there the re-alignment
    keeps ``dm.align``'s step pattern. Where ``symmetricP1`` cannot align a pair (one clip more
    than about twice as long), ``dm.align``'s is used, with a :class:`~dynmodel.QualityWarning`;
    the table's ``attrs["realign_step_pattern"]`` says which. Populations of 11 still flagged
    8 % on fresh seeds: item 15;
15. *both nulls* (``null_scale="both"``, the default below 20 in round five): each p-value
    is the larger of the simulated null's (widened by the data, item 7) and the members' own
    (item 13), so a sequence is flagged only where the model of the population and the other
    members' spread both find it far. The larger of two valid p-values is a valid p-value
    under either null. On fresh seeds through the public path, Gaussian populations of 11: "data"
    alone flagged 8.0 % (300 populations) and 8.5 % (200 more), the members alone 9.2 % (round
    four, cached); together 4.7 % (2.6-7.7) and 4.5 % (2.1-8.4), and 2-3 % on populations that
    say a GRID clip; a 5 SD outlier is flagged in 80 % (timing) and 92 % (amplitude) of
    synthetic populations, 93-100 % and 87-93 % of GRID ones (the simulated null alone: 90-93 %
    and 97-100 %). The price is a conservative body: 3.3-3.9 % of p-values at 0.05 (nominal 5 %)
    (item 16 keeps the flags and removes the price). It is kept as an option;
16. *one null's p-value, confirmed by the other's where a flag is made*
    (``null_scale="data+members"`` below 20 sequences, ``"members+data"`` from 20: the
    defaults). Under homogeneity a Holm (or Bonferroni) flag needs the smallest p-value at or
    below ``level / K``; every other p-value only moves later steps. So the reported p-value is
    the first null's, and where it lies below ``level / K`` the larger of the two nulls'. The
    event ``p <= t`` is then contained in ``p_first <= t`` for every ``t``, and in
    ``max(p_first, p_second) <= t`` below the threshold: the body keeps the first null's
    calibration, and the family-wise rate is that of item 15. Below 20 sequences the first is
    the simulated null widened by the data (item 7; its body is calibrated, 4.9-5.6 % at 0.05,
    but its far tail is too light), from 20 the members' own (item 13), confirmed by the
    simulated one where its draws can resolve ``level / K`` (``1/(n_bootstrap + 1) < level /
    K``: up to 49 sequences with 999 draws at 5 %; beyond, the members' alone). On the cached
    p-values of both nulls (seeds 1000-1299, n = 11; GRID bbaf2n seeds 2000-2199, n = 30),
    the rule had the family-wise rate of item 15 (4.7 %, 4.5 %) with 4.9 % of p-values at 0.05
    (item 15: 3.9 %, 3.7 %; the members' alone at 30: family-wise 10 %). Then on seeds never
    used before (6000+, planted 400000+), through the public path: populations of 11,
    family-wise 3.3 % (1.6-6.0) of 300, 5.0 % (4.3-5.8) at 0.05, a 5 SD outlier flagged in
    86.7 % (timing) and 96.7 % (amplitude), 3 SD 35.0 % and 71.7 %; of 30, family-wise 6.0 %
    (2.8-11.1) of 150 synthetic populations, 1.7 % (0.5-3.8) of 300 that say bbaf2n (the
    members' null alone had 9 % of 300 there) and 2 % lbbc2a, 4.4-5.0 % at 0.05; timing 5 SD
    91.7 %, amplitude 100 %. **Not met**: 7.7 % (4.9-11.3) of 300 that say swiz3n, whose
    flagged members' re-alignments froze 22 % of frames against 9 % (both nulls agree on
    them; the frozen fraction cannot discount them, as a planted timing outlier freezes more
    too). ``benchmarks/README.md`` (round six) has the rest; item 17 fixes it;
17. *a second re-alignment where a flag is made* (``confirm_smoothing=9``, the default from 20
    to 49 sequences, with either Gaussian null). The members flagged in populations of 30 that
    say swiz3n were artefacts of one re-alignment's path: on features smoothed over 9 frames
    (Savitzky-Golay, ``dm.align``'s default on real speech) the same re-alignment finds other
    paths, and 8 of the 8 members flagged on seeds 6000-6099 were no longer flagged (the
    smoothed re-alignment flagged 4 others). As with the nulls (item 16), each p-value is the
    first re-alignment's, and below ``level / K`` the larger of the two re-alignments'; so a
    flag needs both paths to find the member far, while odd timing shows in both. The
    smoothed re-alignment, nearly as accurate on timing as the first, is the confirming one.
    Three others were tried on the same cached p-values (seeds 6000-6099, planted
    400000-400059) and not kept. Confirmation by the step pattern ``symmetric1`` or
    ``symmetric2``: their timing is less accurate (a 3 SD timing outlier among 30 flagged in
    17-18 % against 27 %); ``symmetric2`` then also failed on fresh seeds (7000+, planted
    500000+: swiz3n 3.0 % of 300, but a 5 SD timing outlier among 20 flagged in 68 %, among 30
    in 75 %). The smoothed re-alignment *instead of* the first (swiz3n 8 % -> 4 %) failed on
    fresh seeds (8000+, planted 600000+): lbbc2a rose to 13 % of 100 and populations of 20 to
    6.7 % (timing 5 SD 77 %). On seeds never used before (homogeneous 9000+, planted 700000+),
    through the public path: populations of 30 that say swiz3n, family-wise 2.0 % (0.7-4.3)
    of 300 (round six 7.7 %), 4.9 % of p-values at 0.05, a 5 SD outlier flagged in 91.7 %
    (timing) and 100 % (amplitude); bbaf2n 0.7 % of 150, lbbc2a 0.0 % of 100; synthetic 1.3 %
    (0.2-4.7) of 150, 4.3 % at 0.05, timing 5 SD 81.7 % (round six 91.7 %), 3 SD 15.0 %
    (38.3 %), amplitude 100 % and 60.0 % (75.0 %); populations of 20, 0.7 % of 150, 5.0 % at
    0.05, timing 5 SD 83.3 % (91.7 %). The price is timing power, most at 3 SD: a flag now
    needs a timing difference both paths resolve. Below 20 sequences it is not used (timing 5
    SD among 11: 87 % -> 72 %), nor from 50 (``CONFIRM_BELOW``: not measured there; at 100 the
    members' null alone held, item 13);
18. *tails from the data* (``tails="auto"``, an option): the Gaussian default's p-values, and
    where the *other* sequences look heavy-tailed a flag must also be confirmed by the t3 null
    (item 9). For each sequence, Mardia's multivariate kurtosis ``b₂`` of its leave-one-out set
    in the set's 2 leading principal components is compared with that of Gaussian samples of
    the same size (``b₂`` is affine invariant, so that reference is exact; :func:`_tail_test`);
    where the test's p-value is below ``TAIL_TEST_LEVEL`` = 0.3, each p-value below ``level /
    K`` is the larger of the default's and the t3 null's (the rule of items 16 and 17). A
    planted outlier is not in its own leave-one-out set, so its set looks Gaussian and its flag
    stands; in a heavy-tailed population most sets look heavy. The table's "heavy-tail test
    p-value", "typicality p-value (Gaussian null)" and "typicality p-value (heavy-tailed null)"
    show each part. Chosen on seeds 10000-10099 (t3) and 800000-800059 (planted), where
    Mardia's test in 2 modes gave the best trade-off of the statistics tried (Mardia in 1, 3 and
    7 modes, marginal kurtosis, a Student-t fit of the scores' degrees of freedom, the
    feature-wise kurtosis); at n = 30 the set without a t3 population's most extreme member is
    told from the set without a planted outlier with AUC 0.76-0.88 (``typicality_null_tails.py
    --sequences 30 --populations 30 --tail-information``; up to 0.91 on the 100 + 60 populations
    the rule was chosen on), at n = 11 with 0.51-0.67 (round three) and 0.72-0.77 (the choice
    populations). On
    seeds never used before (homogeneous 12000+, planted 950000+), through the public path: t3
    populations of 11, family-wise 13.0 % (7.1-21.2) of 100 against 25.0 % with the default on
    the same populations; of 30, 16.0 % (9.4-24.7) against 40.0 %; Gaussian populations,
    1.0 % (11, 100) and 1.7 % (30, 60), the body unchanged (4.6 % and 3.8 % at 0.05); a 5 SD
    outlier of a Gaussian population flagged in 78.3 % (timing) and 86.7 % (amplitude) of 60
    populations of 11, against 90.0 % and 100 % with the default, and in 70.0 % and 83.3 % of
    30, against 81.7 % and 100 %. So it halves the heavy-tailed family-wise rate (still above
    7 %) for 10-17 points of power, where ``tails=3`` holds the rate and loses nearly all of it.
    On populations of 30 that say GRID swiz3n it holds the rate (t3: 3.3 % of 60 against
    33.3 %) but finds a 5 SD outlier in 71.7 % (timing) and 70.0 % (amplitude) of 60, against
    93.3 % and 96.7 %. It is not the default: its power sits at the edge of what is asked.
    With round nine's corrected t3 null (item 9), on the same seeds: t3 populations of 11,
    11.0 % (of 30: 16.0 %, unchanged); 5 SD timing 76.7 % and amplitude 81.7 % among 11 (70.0 %
    and 83.3 % among 30, unchanged); on seeds never used before (40000+, planted 990000+): t3,
    12.0 % (11) and 6.0 % (30), against 24 % and 25 % with the default; Gaussian, 5.0 % (11) and
    0.0 % (30); timing 61.7 % and amplitude 76.7 % / 75.0 % (11 / 30). Item 19 says why no
    setting of it can reach both targets;
19. *what no rule can have: the heavy-tailed rate and the power together*
    (``benchmarks/typicality_bounds.py``). Issue #18 asks for a family-wise rate of at most 7 %
    on heavy-tailed homogeneous populations and for a 5 SD outlier of a Gaussian population to
    be found in 70 % (timing) and 80 % (amplitude). One rule cannot have both:

    - *in general*, for any test that treats the sequences alike. Let each speaker,
      independently with probability ``1/n``, carry a planted outlier's shift
      (``simulate_aligned(contamination=...)``). The speakers are then independent draws from
      one heavy-tailed distribution: a homogeneous population. With exactly one shifted speaker
      (probability ``(1 - 1/n)^(n-1)``, above ``1/e``: 0.386 at n = 11, 0.374 at 30) it *is* the
      planted case, with the outlier at a random index. A test that finds a planted outlier with
      probability ``π`` therefore flags such a population with probability at least ``0.37 π``:
      26-27 % for the 70 % timing power asked, 30-31 % for 80 % amplitude; a 7 % rate allows
      at most 18-19 % power. Through the public path (``calibrate_typicality.py
      --populations-of contaminated``, seeds 21000+) the default flags 41 % of 100 such
      populations of 11 and 47 % of 60 of 30, the shifted speaker (when alone) in 85 % of
      both, and no other speaker in any. Whether a far-out speaker is atypical or a heavy
      tail is the model's choice, not the data's;
    - *for Student t speakers* (the calibration's heavy-tailed populations: each coefficient a
      t with 3 df), even on the *true* coefficients, with no alignment. A test does not know
      the population's scale, so it judges each speaker against the others. The leave-one-out
      distance in the others' covariance, in their standard deviations or in their median
      absolute deviations, each with its exact null under t3 speakers, keeps the rate (3.8-5.7
      %), but finds a 5 SD planted outlier in only 5-11 % of populations of 11 and at most 1 %
      of 30. With Gaussian nulls the distances in standard deviations and in median absolute
      deviations find it (81-100 %) but flag 34-93 % of t3 populations (the covariance, which
      10 speakers estimate poorly in 7 dimensions, finds it in only 17 % at n = 11). Two rules
      have both on the truth. One asks a speaker to be far in at least three coefficients (the
      distance without its two largest terms: t3 rate 6.2 % and 5.3 %, power 100 %), because
      the simulation draws each coefficient's tail independently. The other looks at the
      *others'* tails (``tails="auto"``'s rule): the t3 null where their pooled kurtosis lies
      above its 90th percentile for Gaussian others, the Gaussian null elsewhere. With 29 others
      it has both (t3 5.0 %, Gaussian 4.9 %, power 91 %); with 10 it has not (t3 25.5 % at 92 %
      power, or 13.9 % at 73 % with a 30 % test). Through the alignment the others' tails are
      seen less well (item 18: AUC 0.76-0.91 at n = 30), and the first rule needs the
      coefficients on their own axes: on the model's modes the trimmed distance finds a planted
      timing outlier in only 5 % at the t3 rate,
      even when calibrated on 400 t3 populations themselves (an oracle; part 4 of the script):
      a t3 population's farthest member spreads its distance over the modes as a planted one
      does (the largest mode's share, median 0.45 against 0.45 and 0.42). With the same oracle
      calibration the pipeline's distance finds 4 % of the timing outliers and 72 % of the
      amplitude ones, its studentized residual 41 % and 43 %.

    So no rule has both under every heavy-tailed population; under t3 speakers one could at n =
    30 if the others' tails were seen as clearly as the true coefficients show them, and not even
    then at n = 11. The default is the Gaussian null, for the power: its flags mean "outside what
    a Gaussian population of the others predicts". ``tails=3`` keeps the rate under t3 speakers
    (item 9): its flags mean "outside even a heavy-tailed population". ``tails="auto"`` is the
    rule that looks at the others' tails, through the DTW: it lies between (item 18).
    Which to use is a study's decision about what it calls atypical, and the report says
    which was used;
20. *with ``tails=ν``, from 20 sequences the members' body* (``null_scale="auto"`` then means
    "members+data", as for the Gaussian default; item 16). The heavy-tailed simulated null alone
    had a conservative body at n = 30 (2.5 % of p-values at 0.05 on t3 populations, 5.0 %
    family-wise). Now the members' own null (item 13; it has no tails of its own) gives every
    p-value, and below ``level / K`` the heavy-tailed null must agree, so each flag is still the
    heavy-tailed null's while the body is the members'. On seeds never used before (40000+ and
    45000+, planted 995000+): t3 populations of 30, family-wise 5.0 % and 8.0 % of 100 each
    (6.5 % of the 200), 5.6 % and 5.8 % of p-values at 0.05; Gaussian populations of 30,
    0.0 % of 60 and 4.8 % at 0.05; a 5 SD outlier of a Gaussian population found in 5.0 %
    (timing) and 10.0 % (amplitude) of 60. Below 20 sequences the simulated null alone (4.1 % at
    0.05 under t3 at n = 11). With ``tails=`` the explicit ``"data+members"``,
    ``"members+data"`` and ``"both"`` are accepted; ``"members"`` alone is refused (it would
    ignore the tails). ``tails="auto"`` confirms with the heavy-tailed null's simulated
    p-values, as before.

**Which null is the default, and why (below 20 sequences the Gaussian simulated null widened by
the data, from 20 the members' own; each confirmed by the other below the first Holm threshold,
item 16).** Measured on the public
path (``benchmarks/calibrate_typicality.py``, ``benchmarks/typicality_null_tails.py``; numbers
in ``benchmarks/README.md``). With heavy-tailed speakers (Student t, df = 3, per coefficient)
the Gaussian null flags at least one member in 37-45 % of homogeneous populations of 11. The
flagged members are not mainly alignment failures: their frozen fraction is higher than the
others' (median 0.20 against 0.11), but two in three are the population's most extreme member
in the *true* coefficients (median true norm 4.4 SD against 1.9): heavy-tailed populations
contain speakers as far out as a planted outlier. So no quality gate fixes the rate. A
heavier null does, but at the price of the power the test exists for. On the same alignments
(min-P, 60 populations each; round three, a multivariate t, before item 9's per-coordinate
tails), a multivariate-t null with ν = 8 brings the t3 family-wise rate
of populations of 11 from 42 % to 10 %, ν = 6 to 8 % and ν = 5 to 5 %, but the planted 5 SD
timing outlier in a Gaussian population is then flagged in 33 %, 25 % and 12 % of populations
instead of 78 %. Two data-driven tails were tried and not kept: fitting the tail shape to the
members' own upper quantiles (30 % under t3, 40 % power), and choosing each member's null
tails from the multivariate (Mardia) kurtosis of *its own* leave-one-out set, so that a
planted outlier cannot make its own null heavier (t3 family-wise 17 %, Gaussian timing power
48 %). Ten sequences cannot tell a t3 population from a Gaussian one: the kurtosis of the
set without the t3 population's most extreme member and that of the set without a planted
outlier overlap (AUC 0.51-0.67 for the kurtosis statistics tried, 30 populations each;
``benchmarks/typicality_null_tails.py --tail-information``). At n = 30 the bound is
tighter still: even a test that knew every speaker's *true* coefficients and their scale, and
flagged the farthest, could not keep the family-wise rate at 7 % under t3 (its threshold, 10.9
SD, lies beyond a 5 SD planted member, caught in 16 %). A distance that must be measured
against the others (a real test does not know the scale), with a null exact under t3, finds it
in at most 11 % at n = 11 too; and no rule at all has both under every heavy-tailed
population (item 19). The default therefore stays Gaussian: the simulated null widened by the
data up
to 19 sequences, the members' own from 20, each confirmed by the other where it would flag (item
16; on t3 populations of 11 it flags 23 %, as "both" does), and from 20 by a second
re-alignment (item 17). ``tails=3`` is
the option for a user who knows the population is heavy-tailed and accepts the lost power
(item 9).
Its flags then mean "outside even a heavy-tailed population". ``tails="auto"`` (item 18) is the
middle course: it asks the t3 null to agree only where the other sequences look heavy-tailed,
and keeps most of the power (a 5 SD timing outlier among 11 found in 78 % against 90 %) while
halving the heavy-tailed family-wise rate (13 % against 25 % at n = 11, 16 % against 40 % at
30), which is still above 7 %: the tails of 10-29 speakers, seen through the DTW, are too
uncertain to tell a far-out speaker of a heavy-tailed population from an outlier of a Gaussian
one reliably. Every flag is reported with
its alignment's frozen fraction. The distance is measured in at most 7 modes
(``MAX_MODES``; see ``modes`` in :func:`loo_statistics`). This brought Gaussian populations of 30
from 30 % to 10 % family-wise, with the same timing power.

The quality of the alignment that put each sequence on the time base it was judged on (its path,
cost and frozen-frame fraction) is reported next to every p-value, and
:func:`dynmodel.dynamics.results.explain_typicality` says in plain words what each can and
cannot tell.

The p-values of all sequences are then corrected for testing many
(:func:`statsmodels.stats.multitest.multipletests`, Holm by default) and a sequence is flagged
"atypical" when its corrected p-value is at most ``level``.

Examples
--------
>>> from dynmodel.dynamics.simulate import simulate_aligned
>>> from dynmodel.dynamics import DynamicsModel
>>> aligned, _ = simulate_aligned(n_sequences=8, seed=6, plant=(2, "amplitude", 6.0))
>>> result = typicality(DynamicsModel(n_modes=2), aligned, n_bootstrap=199, random_state=0)
>>> result.to_dataframe()["atypical at 5 %"].idxmax()
's3'
"""

from __future__ import annotations

import functools
import numbers

import numba
import numpy as np
import pandas as pd
import scipy.stats as st
import xarray as xr
from scipy.special import owens_t
from statsmodels.stats.multitest import multipletests
from threadpoolctl import threadpool_limits

from .. import _dims as D
from .._validation import check_int, check_option, check_range, check_type
from ..alignment.dtw import STEP_PATTERNS
from .model import DynamicsModel

__all__ = ["typicality", "loo_statistics", "CORRECTIONS"]

#: the most modes the distance is measured in by default (``modes="model"``; see loo_statistics)
MAX_MODES = 7
#: quantiles of the members' statistics the null is checked against (null_scale="data")
WIDEN_QUANTILES = (0.5, 0.75, 0.9)
_MAX_UNIQUE = 200  # dimensions of unique variation simulated (beyond, chi-square is near normal)
CORRECTIONS = ("holm", "bonferroni", "fdr_bh", "none")
NULL_SCALES = ("auto", "data+members", "members+data", "members", "data", "model", "both")
#: null_scale="auto" below this many sequences: the simulated null widened by the data, confirmed
#: by the members' own below the first Holm threshold ("data+members", item 16); from it, the
#: members' own null, confirmed by the simulated one where 999 draws can resolve that threshold
#: ("members+data", up to 49 sequences at 5 %), else alone ("members", item 13)
MEMBERS_NULL_FROM = 20
#: the DTW step pattern of the leave-one-out re-alignment with the Gaussian nulls
#: (``realign_step_pattern="auto"``; item 14)
REALIGN_STEP_PATTERN = "symmetricP1"
#: the Savitzky-Golay window (frames) of the features the confirming re-alignment compares from
#: ``MEMBERS_NULL_FROM`` sequences with the Gaussian nulls (``confirm_smoothing="auto"``; item 17)
CONFIRM_SMOOTHING = 9
#: ... up to this many sequences (excluded): measured from 20 to 30; at 100 the members' null
#: alone held (item 13) and the second re-alignment, which doubles the time, was not measured
CONFIRM_BELOW = 50
#: ``tails="auto"``: a leave-one-out set is heavy-tailed when Mardia's kurtosis test of its
#: ``TAIL_TEST_MODES`` leading principal components gives a p-value below ``TAIL_TEST_LEVEL``; its
#: flags must then be confirmed by a null with ``AUTO_HEAVY_TAILS`` degrees of freedom (item 18)
TAIL_TEST_MODES = 2
TAIL_TEST_LEVEL = 0.3
AUTO_HEAVY_TAILS = 3.0


def _span(features):
    """Mean, orthonormal basis of the centred span and eigenvalues of a set of rows."""
    mu = features.mean(0)
    u, s, vt = np.linalg.svd(features - mu, full_matrices=False)
    keep = s > max(s[0], 1e-300) * 1e-9 if s.size else np.zeros(0, bool)
    return mu, u[:, keep] * s[keep], vt[keep], s[keep] ** 2 / (len(features) - 1)


def _in_span_stats(coords_train, coords_new, q, level=False):
    """D² and in-span residual of new rows against training rows, batched.

    ``coords_train`` (B, n, d), ``coords_new`` (B, d): coordinates in a common basis of the span.
    With ``level``, also the training rows' own leave-one-out residual level
    (:func:`_residual_level`).
    """
    mu = coords_train.mean(1, keepdims=True)
    _, s, vt = np.linalg.svd(coords_train - mu, full_matrices=False)
    lam = s[:, :q] ** 2 / (coords_train.shape[1] - 1)  # (_: the left singular vectors)
    y = coords_new - mu[:, 0]
    z = np.einsum("bjd,bd->bj", vt[:, :q], y)
    d2 = (z ** 2 / lam).sum(1)
    q_in = np.maximum((y ** 2).sum(1) - (z ** 2).sum(1), 0.0)
    out = (d2, q_in)
    if level:
        out += (_residual_level(_ * s[:, None, :], q, centred=True),)
    return out


def _residual_level(coords_train, q, centred=False):
    """Mean leave-one-out residual of a set of rows, batched: ``(B, n, d)`` -> ``(B,)``.

    Each row is judged against the other ``n - 1`` exactly as a new sequence is judged against
    the training set (``q`` modes refitted without it), so this is an honest, out-of-sample
    measure of how large a residual is *in this set*.

    No PCA is refitted: leaving row ``i`` out changes the scatter matrix by a rank-one downdate,
    ``S_{-i} = S - ρ c cᵀ`` (``c`` the row minus the mean of all, ``ρ = n/(n-1)``), and the
    left-out row minus the others' mean is ``ρ c``. In the eigenbasis of ``S`` (eigenvalues
    ``λ``, the row's coordinates ``a``) the downdated eigenvalues ``μ_k`` are the roots of the
    secular equation ``ρ Σ_l a_l²/(λ_l - μ) = 1``, one in each ``(λ_{k+1}, λ_k)``, found by
    bisection; the row's squared projection on the ``k``-th eigenvector of the others is
    ``1 / Σ_l a_l²/(λ_l - μ_k)²`` (Golub 1973; Bunch, Nielsen & Sorensen 1978). One SVD of the
    whole set instead of ``n`` (tests check it against refitting each set). With ``centred``
    the rows are already their coordinates in their own centred span, in decreasing order of
    variance (``U S`` of the set's SVD).
    """
    x = np.asarray(coords_train, dtype=float)
    if not centred:
        u, s, _ = np.linalg.svd(x - x.mean(1, keepdims=True), full_matrices=False)
        x = u * s[:, None, :]
    n = x.shape[1]
    return _downdated_residuals(x, min(int(q), x.shape[2] - 1)).mean(1)


@numba.njit(cache=True)
def _downdated_residuals(x, q):  # pragma: no cover (numba)
    """Leave-one-out residual of every row, by the rank-one downdate (see :func:`_residual_level`)."""
    nb_, n, r = x.shape
    rho = n / (n - 1.0)
    out = np.zeros((nb_, n))
    lam = np.zeros(r)
    for b in range(nb_):
        for l in range(r):
            acc = 0.0
            for i in range(n):
                acc += x[b, i, l] ** 2
            lam[l] = acc
        for i in range(n):
            total = 0.0
            for l in range(r):
                total += x[b, i, l] ** 2
            total *= rho * rho
            for k in range(q):
                lo, hi = lam[k + 1], lam[k]
                if hi <= lo:
                    continue
                mu = 0.5 * (lo + hi)
                for _ in range(60):  # Newton's steps, kept inside the bracket (else bisection)
                    f, slope = -1.0, 0.0
                    for l in range(r):
                        t = x[b, i, l] ** 2 / (lam[l] - mu)
                        f += rho * t
                        slope += rho * t / (lam[l] - mu)
                    if f > 0.0:  # f increases with the root: it is below mu
                        hi = mu
                    else:
                        lo = mu
                    step = mu - f / slope if slope > 0.0 else 0.5 * (lo + hi)
                    if not lo < step < hi:
                        step = 0.5 * (lo + hi)
                    if abs(step - mu) <= 1e-12 * abs(mu) or hi - lo <= 1e-14 * abs(hi):
                        mu = step
                        break
                    mu = step
                weight = 0.0
                for l in range(r):
                    weight += x[b, i, l] ** 2 / (lam[l] - mu) ** 2
                if weight > 0.0 and np.isfinite(weight):
                    total -= 1.0 / weight
            out[b, i] = max(total, 0.0)
    return out


def _outside_null(train):
    """(g, h) of the scaled chi-square of the out-of-span residual of a new row (see module doc)."""
    n = len(train)
    residuals = []
    for i in range(n):
        others = np.delete(train, i, 0)
        mu, _, vt, _ = _span(others)
        y = train[i] - mu
        residuals.append(y - vt.T @ (vt @ y))
    r = np.array(residuals)
    gram = r @ r.T
    theta1 = float(np.mean(np.diag(gram)))
    off = gram[~np.eye(n, dtype=bool)]
    theta2 = float(np.mean(off ** 2)) if off.size else 0.0
    if theta1 <= 1e-300:
        return 0.0, 1.0
    h = theta1 ** 2 / theta2 if theta2 > 0 else 1e6
    theta1 *= (1 + 1 / n) / (1 + 1 / (n - 1))
    return theta1 / h, h


def _median_square(tails="gaussian"):
    """Median of the square of a unit-variance coordinate of the population model: 0.455 (the
    median of ``χ²₁``) for Gaussian speakers, ``(ν - 2)/ν`` times the median of ``F(1, ν)`` for
    Student t speakers (0.195 at ν = 3: a t's body is narrower than a normal's of the same
    variance)."""
    if tails == "gaussian":
        return float(st.chi2.ppf(0.5, 1))
    nu = float(tails)
    return float((nu - 2.0) / nu * st.f.ppf(0.5, 1, nu))


def _honest_variances(train, robust=True, tails="gaussian"):
    """Variance a *new* sequence has along each eigendirection of the training set.

    Sample eigenvalues are biased: the leading ones are too large (the directions are chosen to
    maximise them), the trailing ones too small. Each training sequence is projected on the
    eigendirections of the others (minus their mean); the mean square of its j-th coordinate,
    divided by ``1 + 1/(n-1)`` for the estimated mean, estimates the variance along the j-th
    direction of a set of that size (the last direction, which ``n - 1`` sequences do not have,
    repeats the one before). With ``robust`` the mean square is replaced by the median square
    over the median of a chi-square with one degree of freedom (0.455), so that one sequence far
    from the others does not inflate every variance and hide itself and everyone else; with
    ``tails=ν`` over the median square of a unit-variance Student t (:func:`_median_square`), so
    that the variances are those of the heavy-tailed population the null simulates.
    """
    n = len(train)
    z2 = np.zeros((n, n - 1))
    for i in range(n):
        mu, _, vt, _ = _span(np.delete(train, i, 0))
        z = vt @ (train[i] - mu)
        if z.size:
            z2[i, : z.size] = z[: n - 1] ** 2
            z2[i, z.size:] = z[-1] ** 2
    centre = np.median(z2, axis=0) / _median_square(tails) if robust else z2.mean(0)
    return centre / (1 + 1 / (n - 1))


def _predictive_scales(g_unique, h, honest, n, n_draws, rng, tails="gaussian"):
    """Variances of the simulated population on every draw, with their estimation uncertainty.

    ``θ₁`` (hence ``g``) is a mean of ``n`` leave-one-out residuals, each about ``g·χ²_h``, and
    each honest variance a median of ``n`` squared coordinates over the median of ``χ²₁``: so the
    estimate is the truth times a known random factor ``W`` (``χ²_{nh}/(nh)``, the median of
    ``n`` ``χ²₁`` over 0.455). Each draw divides the estimates by a fresh ``W`` (the fiducial
    distribution of a scale), so the null is that of the population *given the estimates*, not of
    a population equal to them. With ``tails=ν`` the squared coordinates are those of Student t
    speakers, so ``W`` is the median of ``n`` squared unit-variance t's over their median
    (:func:`_median_square`). Returns arrays broadcasting to ``(n_draws, 1, 1)`` and
    ``(n_draws, 1, d)``.
    """
    var_unique = np.full((n_draws, 1, 1), float(g_unique))
    if g_unique > 0:
        dof = n * h
        var_unique = var_unique / (rng.chisquare(dof, (n_draws, 1, 1)) / dof)
    squares = rng.chisquare(1, (n_draws, n, len(honest)))
    if tails != "gaussian":
        squares = squares * _tail_scales(tails, squares.shape, rng) ** 2
    w = np.median(squares, axis=1) / _median_square(tails)
    return var_unique, honest[None, None, :] / w[:, None, :]


def _judged(model, aligned, realign, step_pattern=None, smoothing=None):
    """All sequences as judged, and per sequence: (training dataset, its trajectory (R, M),
    time map (R,), alignment quality)."""
    if realign:
        from .realign import realignments

        # shortest paths, never consensus routes: see item 5 of the module docstring; the
        # sequences re-aligned all together (for the number of modes) the same way, item 10
        everyone, cases = realignments(aligned, consensus=False, step_pattern=step_pattern, smoothing=smoothing)
        return everyone, [(name, case.others, case.trajectory, case.time_map, {
            "alignment path": case.path, "alignment cost": case.cost, "frozen frames": case.frozen_fraction})
            for name, case in cases.items()]
    return aligned, _judged_as_given(model, aligned)


def _judged_as_given(model, aligned):
    names = [str(s) for s in aligned[D.SEQUENCE].values]
    K = len(names)
    x, h = model._check_aligned(aligned)
    cost = aligned["cost"].values if "cost" in aligned else np.full(K, np.nan)
    frozen = aligned["frozen_fraction"].values if "frozen_fraction" in aligned else np.full(K, np.nan)
    paths = aligned["path"].values if "path" in aligned else names
    for k, name in enumerate(names):
        others = aligned.isel({D.SEQUENCE: [i for i in range(K) if i != k]})
        yield name, others, x[k], h[k], {"alignment path": str(paths[k]), "alignment cost": float(cost[k]),
                                         "frozen frames": float(frozen[k])}


def _tail_scales(tails, shape, rng):
    """Scale factors of the simulated population (any shape): 1 (Gaussian) or a t's ``sqrt((ν-2)/χ²_ν)``."""
    if tails == "gaussian":
        return np.ones(shape)
    nu = float(tails)
    return np.sqrt((nu - 2.0) / rng.chisquare(nu, shape))


def loo_statistics(model, aligned, n_bootstrap=999, random_state=0, modes="model", realign="auto", tails="gaussian",
                   null_scale="auto", rate_floor=0.45, realign_step_pattern="auto", level=0.05,
                   realign_smoothing=None, confirm_smoothing="auto"):
    """Leave-one-out distance, residual and simulated-null p-values of every sequence.

    Parameters
    ----------
    model : DynamicsModel
        Hyperparameters to use (fitted or not); it is refitted without each sequence. The
        number of modes is that of a fit on all sequences, at most ``K - 4``.
    aligned : xarray.Dataset
        ``aligned`` dataset with at least 5 sequences.
    n_bootstrap : int
        Simulated null draws (p-values are multiples of ``1/(n_bootstrap + 1)``).
    random_state : int or numpy.random.Generator
    modes : "model", "all" or int
        Modes in which the distance is measured: as many as the model keeps when fitted on all
        sequences, at most ``MAX_MODES`` = 7 ("model"), every mode the leave-one-out fit can
        estimate well ("all", ``K - 4``), or a number. Each is capped at ``K - 4``. The cap of 7
        is what 11 sequences allow (``K - 4``), so it changes nothing up to 11. At 30 the
        model's 95 % of variance keeps 12-15 modes; the trailing ones carried false flags.
        Measured on 20 Gaussian populations of 30 through ``dm.align``, with the model's 14
        modes, 7 and 4: family-wise 30 %, 10 % and 5 %; at 0.05, 9.5 %, 6.7 % and 5.3 %. A 5 SD
        timing outlier (10 populations) was flagged in 80 %, 80 % and 40 %.
    realign : "auto" or bool
        Judge each sequence on a common time base made without it
        (:mod:`dynmodel.dynamics.realign`): needs an aligned dataset made by ``dm.align``.
        ``"auto"``: when the dataset allows it. False: every sequence stays on the given time
        base (the reference then judges itself on its own frames: not advised). The
        re-alignment uses shortest paths, also for a dataset aligned with consensus routes
        (module docstring, item 5).
    realign_step_pattern : {"auto", "symmetricP1", "symmetric1", "symmetric2"} or None
        The DTW step pattern of that re-alignment. "auto" (default): ``"symmetricP1"`` with the
        Gaussian nulls, ``dm.align``'s with ``tails=`` (module docstring, item 14). None:
        ``dm.align``'s. The slope limit of ``"symmetricP1"`` keeps a far-out member's path from
        freezing, which the members' null read as atypicality on real GRID content (populations
        of 30: family-wise 13 % -> 9 % and 14 % -> 6 %) and which hid timing outliers (5 SD,
        n = 11: flagged in 78 % -> 93 %); with ``tails=3`` it raised the family-wise rate (t3
        populations of 11: 7 % -> 11 %). Where it leaves a pair of clips without a warping path
        (one more than about twice as long), ``dm.align``'s is used and a
        :class:`~dynmodel.QualityWarning` says so. The table's ``attrs["realign_step_pattern"]``
        records the one used.
    tails : "gaussian", "auto" or float
        Tails of the simulated population: Gaussian (default), or each speaker's effect along
        each shared direction a Student t with that many degrees of freedom (> 2), for
        heavy-tailed populations (module docstring, item 9; the simulated null is then used at
        every size). "auto": the default's p-values, and where a sequence's leave-one-out set
        is heavy-tailed (Mardia's kurtosis test in its 2 leading modes, p < 0.3) a flag must be
        confirmed by the t3 null (item 18; round nine, two sets of seeds: t3 family-wise 11-12 % at
        n = 11 and 6-16 % at 30, a 5 SD timing outlier of a Gaussian population found in 62-77 %
        and 62-70 %).
        Measured through the public path (round nine, seeds never used before): ``tails=3``
        holds the family-wise rate under t3 speakers (5.3 % of 300 populations of 11, 5.0 % of
        100 of 30, against 22-25 % and 40-45 % with the default) but flags a 5 SD timing outlier
        in 20 % and 7 % of Gaussian populations (against 87 % and 92 % with the default). It is
        not the default for that reason: no rule has both (module docstring, item 19). From 20
        sequences ``null_scale="auto"`` then means "members+data" with the heavy-tailed null as
        the confirming one (item 20).
    null_scale : {"auto", "data+members", "members+data", "both", "members", "data", "model"}
        The null each part (distance, residual) is judged against. "auto" (default, with
        ``tails="gaussian"``): "data+members" below ``MEMBERS_NULL_FROM`` = 20 sequences,
        "members+data" from 20 while ``1/(n_bootstrap + 1) < level / K`` (999 draws: up to 49
        sequences), "members" beyond; "data" with ``tails=``. "A+B": A's p-values, and below
        ``level / K`` (the first Holm threshold, where a flag is made) the larger of A's and
        B's, so a flag needs both nulls while the body keeps A's calibration (module docstring,
        item 16; fresh seeds: family-wise 3.3 % at n = 11 and 1.7-6.0 % at 30, 7.7 % on
        content like GRID swiz3n's, with 4.4-5.0 % of p-values at 0.05; from 20 a second
        re-alignment must agree too: ``confirm_smoothing``, item 17). The table's
        ``attrs["confirmed below"]`` is ``level / K``.
        "both": each p-value the larger of the "data" and the "members" one everywhere
        (item 15): the same flags, conservative in the body (3.3-3.9 % at 0.05).
        "members": each sequence's log statistic against the prediction interval of the *other*
        sequences' own (Student's t; module docstring, item 13), which includes what the
        alignment does to them; with 20-30 sequences it holds the family-wise rate where the
        simulated null did not (Gaussian populations of 30: 17 % with "data"). "data": the
        simulated null, widened when the sequences' own statistics are, in their median (and,
        from 12 sequences, their 75th and, from 30, their 90th percentile), larger than it says
        (the alignment adds variation the model lacks); never narrowed. "model": the simulated
        null as it is. The table's "null widened by" is the widening factor ("data"); with
        "members" nothing is simulated (faster: 100 sequences in seconds), and it and the
        "typicality p-value (model null)" are NaN.
    rate_floor : float or None
        Rates (source frames per reference frame) below this are floored before judging, when
        the model sets no ``min_rate`` of its own: where a DTW path freezes, the time map's rate
        collapses and its log dominates the distance -- an artefact of the alignment, not timing
        (pilot, 30 populations of 11: without a floor 20 % had a Holm flag, 10 % with 0.33, 3 % with
        0.6; but 0.6 also clipped real slow timing: a 5 SD timing outlier was flagged in 67 % of 12
        populations against 100 % with 0.33 -- 0.45 is the compromise measured in
        ``benchmarks/calibrate_typicality.py``). None: no floor.

    level : float
        The family-wise level the p-values will be corrected at (:func:`typicality` passes its
        own): ``level / K`` is where the second null of "data+members" / "members+data" must
        agree.
    realign_smoothing : int or None
        Savitzky-Golay window (frames) of the features the re-alignment's DTW compares; the time
        maps it finds warp the unsmoothed trajectories, which are what is judged. None
        (default): as ``dm.align`` did; an int: that window (0: none). The table's
        ``attrs["realign_smoothing"]`` records the one used (-1: not re-aligned).
    confirm_smoothing : "auto", int or None
        A second re-alignment, the same but comparing features smoothed over this many frames,
        that must agree where a flag is made: below ``level / K`` each p-value is the larger of
        the two re-alignments' (module docstring, item 17). "auto" (default): from
        ``MEMBERS_NULL_FROM`` = 20 to 49 sequences (``CONFIRM_BELOW`` = 50) with the Gaussian
        nulls, ``CONFIRM_SMOOTHING`` = 9 frames (``dm.align``'s default on real speech; 0 when
        the first re-alignment already compared 9); none below 20 (it cost timing power there),
        from 50 (not measured there) or with ``tails=``. None: no second re-alignment. The table's
        ``attrs["confirmed by smoothing"]`` is its window (-1 for none), and the columns
        "typicality p-value (confirming re-alignment)" and "frozen frames (confirming
        re-alignment)" show what it found.

    Returns
    -------
    pandas.DataFrame
        One row per sequence (columns in plain words), with the quality of the alignment that
        put it on the time base it was judged on.

    Examples
    --------
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, seed=1)
    >>> table = loo_statistics(DynamicsModel(n_modes=1), aligned, n_bootstrap=99)
    >>> bool(table["typicality p-value"].between(0, 1).all())
    True
    """
    check_type("model", model, DynamicsModel)
    check_int("n_bootstrap", n_bootstrap, low=19)
    check_option("realign", realign, ("auto", True, False))
    check_option("null_scale", null_scale, NULL_SCALES)
    check_option("realign_step_pattern", realign_step_pattern, ("auto", None, *STEP_PATTERNS))
    if realign_smoothing is not None:
        check_int("realign_smoothing", realign_smoothing, low=0)
    if confirm_smoothing not in ("auto", None):
        check_int("confirm_smoothing", confirm_smoothing, low=0)
    if tails not in ("gaussian", "auto"):
        if not isinstance(tails, numbers.Real) or isinstance(tails, bool):
            raise ValueError(f"Invalid value for 'tails': allowed are 'gaussian', 'auto' or a number > 2 (the "
                             f"degrees of freedom of a heavy-tailed null), got {tails!r}.")
        check_range("tails", tails, low=2, low_inclusive=False)
    if tails == "auto":
        return _adaptive_tails(model, aligned, n_bootstrap=n_bootstrap, random_state=random_state, modes=modes,
                               realign=realign, null_scale=null_scale, rate_floor=rate_floor,
                               realign_step_pattern=realign_step_pattern, level=level,
                               realign_smoothing=realign_smoothing, confirm_smoothing=confirm_smoothing)
    names = [str(s) for s in aligned[D.SEQUENCE].values]
    K = len(names)
    if K < 5:
        raise ValueError(f"typicality needs at least 5 sequences (4 to judge each one), got {K}.")
    level = check_range("level", level, low=0, high=1, low_inclusive=False, high_inclusive=False)
    if null_scale == "auto":
        null_scale = _auto_null(K, tails, n_bootstrap, level)
    if null_scale == "members" and tails != "gaussian":
        raise ValueError(f"tails={tails!r} sets the tails of the simulated null, but null_scale='members' judges "
                         f"each sequence against the other members' own statistics alone (Gaussian in log "
                         f"scale) and simulates nothing. Use null_scale='auto', 'data' or 'members+data' with "
                         f"tails=, or tails='gaussian' with 'members'.")
    from .realign import can_realign

    from ..exceptions import ATTR, QualityWarning, recorded_warnings, warn

    notes = []  # the fallbacks taken, recorded in the table's attrs as in a dataset's
    if realign == "auto":
        realign = can_realign(aligned)
        if not realign:
            notes += recorded_warnings(warn(QualityWarning(
                f"typicality judged every sequence on the given time base (reference "
                f"{aligned.attrs.get('reference', '?')!r}): the alignment cannot be redone without "
                f"each sequence (no stored source trajectories, or audio/smoothed features), so the "
                f"reference judges itself on its own frames and tends to look typical. Align with "
                f"dm.align(..., features='face', smoothing=0) to re-align."), xr.Dataset(), stacklevel=3))
    rng = np.random.default_rng(random_state)
    params = model.get_params()
    if params.get("min_rate") is None and rate_floor is not None:
        params["min_rate"] = check_range("rate_floor", rate_floor, low=0, high=1, low_inclusive=False)
    if realign_step_pattern == "auto":  # item 14: the heavy-tailed null was calibrated on dm.align's
        realign_step_pattern = REALIGN_STEP_PATTERN if tails == "gaussian" else None
    everyone, judged = _judged(model, aligned, realign, realign_step_pattern, realign_smoothing)
    full = DynamicsModel(**params).fit(everyone)
    if modes == "model":
        q = min(full.n_modes_, MAX_MODES)
    elif modes == "all":
        q = K - 4
    elif isinstance(modes, int | np.integer) and not isinstance(modes, bool) and modes >= 1:
        q = int(modes)
    else:
        raise ValueError(f"Invalid value for 'modes': allowed are 'model', 'all' or an integer >= 1, got {modes!r}.")
    q = int(min(q, K - 4))
    rows, nulls = [], []
    for name, others, x_k, h_k, quality in judged:
        loo = DynamicsModel(**{**params, "n_modes": q}).fit(others)
        qk = loo.n_modes_
        f = loo._features(x_k[None], h_k[None])[0]
        xt, ht = loo._check_same_base(others)
        train = loo._features(xt, ht)
        n = len(train)
        mu, coords, vt, _ = _span(train)
        y = f - mu
        c = vt @ y
        outside = max(float(y @ y - c @ c), 0.0)
        d2, q_in = _in_span_stats(coords[None], c[None], qk)
        d2, residual = float(d2[0]), float(q_in[0]) + outside
        q_bar = max(float(_residual_level(coords[None], qk)[0]), 1e-300)
        if null_scale != "members":  # the members' null simulates nothing (and needs no n² SVDs)
            g, hh = _outside_null(coords)
            nulls.append((_honest_variances(coords, tails=tails)[: coords.shape[1]], g, hh, n, qk))
        F = d2 * n * (n - qk) / (qk * (n + 1) * (n - 1))
        heavy_p = _tail_test(coords)
        rows.append({"sequence": name, "distance (Mahalanobis)": np.sqrt(d2), "residual": residual,
                     "_d2": d2, "_ratio": residual / q_bar,
                     "distance p-value (Hotelling F, modes fixed)": float(st.f.sf(F, qk, n - qk)) if n > qk else np.nan,
                     "modes used": qk, "heavy-tail test p-value": heavy_p, **quality})
    # one simulated null for all sequences: the population model of every leave-one-out set (the
    # median of each of its parameters over the sets, so one far sequence barely moves it), n
    # training sequences plus one new, the PCA refitted on every draw (see the module docstring)
    d2, ratio = (np.array([r.pop(key) for r in rows]) for key in ("_d2", "_ratio"))
    pv = _p_values(d2, ratio, nulls, n_bootstrap, rng, tails, null_scale, gate=level / K)
    for k, row in enumerate(rows):
        for key in ("distance p-value", "residual p-value", "typicality p-value (model null)", "typicality p-value",
                    "null widened by"):
            row[key] = pv[key][k]
    order = ["distance (Mahalanobis)", "residual", "distance p-value", "residual p-value", "typicality p-value",
             "typicality p-value (model null)", "null widened by",
             "distance p-value (Hotelling F, modes fixed)", "modes used", "heavy-tail test p-value",
             "alignment path", "alignment cost", "frozen frames"]
    table = pd.DataFrame(rows).set_index("sequence")[order]
    table.attrs["realigned"] = bool(realign)
    table.attrs["realign_step_pattern"] = str(everyone.attrs.get("step_pattern", "")) if realign else ""
    table.attrs["realign_smoothing"] = int(everyone.attrs.get("smoothing", 0)) if realign else -1
    notes += recorded_warnings(everyone) if realign else []
    if notes:
        table.attrs[ATTR] = "\n".join(notes)
    table.attrs["tails"] = str(tails)
    table.attrs["null_scale"] = null_scale
    table.attrs["confirmed below"] = level / K if "+" in null_scale else np.nan
    table.attrs["rate_floor"] = params.get("min_rate")
    table.attrs["confirmed by smoothing"] = -1
    confirm = _confirming_smoothing(confirm_smoothing, realign, tails, K, table.attrs["realign_smoothing"])
    if confirm is not None:
        _confirm(table, loo_statistics(model, aligned, n_bootstrap=n_bootstrap, random_state=rng, modes=modes,
                                       realign=True, tails=tails, null_scale=null_scale, rate_floor=rate_floor,
                                       realign_step_pattern=realign_step_pattern, level=level,
                                       realign_smoothing=confirm, confirm_smoothing=None),
                 level / K)
    return table


def _confirming_smoothing(asked, realign, tails, n_sequences, first):
    """The feature smoothing (frames) of the confirming re-alignment, None for none (module
    docstring, item 17); ``first`` is the smoothing the sequences were re-aligned on.

    Examples
    --------
    >>> _confirming_smoothing("auto", True, "gaussian", 30, 0), _confirming_smoothing("auto", True, "gaussian", 30, 9)
    (9, 0)
    >>> _confirming_smoothing("auto", True, "gaussian", 11, 0), _confirming_smoothing("auto", True, "gaussian", 50, 0)
    (None, None)
    >>> _confirming_smoothing("auto", True, 3.0, 30, 0) is None
    True
    """
    if asked == "auto":
        if not realign or tails != "gaussian" or not MEMBERS_NULL_FROM <= n_sequences < CONFIRM_BELOW:
            return None
        return CONFIRM_SMOOTHING if first != CONFIRM_SMOOTHING else 0
    if asked is not None and not realign:
        raise ValueError(f"confirm_smoothing={asked!r} asks for a second re-alignment, but the sequences are not "
                         f"re-aligned (realign=False, or a dataset that cannot be: see the warning). Pass "
                         f"confirm_smoothing=None, or align with dm.align(..., features='face', smoothing=0).")
    if asked is not None and asked == first:
        raise ValueError(f"confirm_smoothing={asked!r} is the smoothing the sequences are already re-aligned on; a "
                         f"confirmation needs a different one (e.g. 0 or 9), or None.")
    return asked


def _confirmed(first, second, gate):
    """The confirmation rule of items 16 and 17: ``first``'s p-values, and below ``gate`` (the
    first Holm threshold, ``level / K``) the larger of ``first``'s and ``second``'s.

    Examples
    --------
    >>> _confirmed(np.array([0.001, 0.3]), np.array([0.2, 0.9]), 0.005).tolist()
    [0.2, 0.3]
    """
    first = np.asarray(first, dtype=float)
    return np.where(first >= gate, first, np.maximum(first, second))


def _confirm(table, second, gate):
    """Below ``gate`` each p-value becomes the larger of ``table``'s and the confirming
    re-alignment's (``second``), in place; the confirming p-values and frozen frames are kept as
    columns and the attrs say which smoothing confirmed (module docstring, item 17)."""
    other = second.reindex(table.index)
    for key in ("distance p-value", "residual p-value", "typicality p-value"):
        table[key] = _confirmed(table[key].values, other[key].values, gate)
    table["typicality p-value (confirming re-alignment)"] = other["typicality p-value"].values
    table["frozen frames (confirming re-alignment)"] = other["frozen frames"].values
    table.attrs["confirmed by smoothing"] = int(second.attrs["realign_smoothing"])
    _merge_notes(table, second)


def _merge_notes(table, other):
    """The fallbacks recorded by a second run (``other``) join ``table``'s, each once."""
    from ..exceptions import ATTR

    notes = [x for x in (table.attrs.get(ATTR, ""), other.attrs.get(ATTR, "")) if x]
    if notes:
        table.attrs[ATTR] = "\n".join(dict.fromkeys("\n".join(notes).split("\n")))


def _mardia(scores):
    """Mardia's multivariate kurtosis ``b₂ = mean_i (z_i' S⁻¹ z_i)²`` of centred rows whose
    columns are orthogonal (principal component scores), with ``S`` the covariance (divisor n)."""
    z = scores / np.sqrt((scores ** 2).mean(0))
    return float((((z ** 2).sum(1)) ** 2).mean())


@functools.lru_cache(maxsize=64)
def _mardia_null(n_rows, dims, draws=20_000):
    """Mardia's ``b₂`` of ``draws`` Gaussian samples of ``n_rows`` rows in ``dims`` dimensions,
    sorted. ``b₂`` is affine invariant, so under normality its law depends on nothing else: this
    is a table, made with a fixed seed, not a draw of the caller's.

    Examples
    --------
    >>> null = _mardia_null(29, 2)
    >>> exact = 2 * (2 + 2) * (29 - 1) / (29 + 1)  # E[b2] under normality (Mardia, 1970)
    >>> bool(abs(null.mean() - exact) < 0.02 * exact)
    True
    """
    rng = np.random.default_rng(20261215)
    x = rng.standard_normal((draws, n_rows, dims))
    x -= x.mean(1, keepdims=True)
    u = np.linalg.svd(x, full_matrices=False)[0]
    return np.sort((((u ** 2).sum(2) * n_rows) ** 2).mean(1))


def _tail_test(coords, dims=TAIL_TEST_MODES):
    """The p-value of Mardia's kurtosis test of a leave-one-out set, in its ``dims`` leading
    principal components (``coords``: its centred rows in the eigenbasis, largest first), against
    Gaussian samples of the same size: small when the set is heavier-tailed than a Gaussian
    population's (item 18)."""
    dims = int(min(dims, coords.shape[1]))
    if dims < 1 or len(coords) < 4:
        return np.nan
    null = _mardia_null(len(coords), dims)
    b2 = _mardia(coords[:, :dims])
    return float((1 + len(null) - np.searchsorted(null, b2, side="left")) / (len(null) + 1))


def _adaptive_tails(model, aligned, random_state, level, null_scale, **options):
    """``tails="auto"`` (module docstring, item 18): the Gaussian default's p-values; where a
    sequence's leave-one-out set is heavy-tailed (its Mardia test below ``TAIL_TEST_LEVEL``), a
    p-value below ``level / K`` stands only where the heavy-tailed null (``AUTO_HEAVY_TAILS``)
    agrees (the larger of the two is kept, as in items 16 and 17)."""
    rng = np.random.default_rng(random_state)
    table = loo_statistics(model, aligned, random_state=rng, level=level, tails="gaussian", null_scale=null_scale,
                           **options)
    heavy_null = null_scale if null_scale in ("data", "model") else "data"  # its simulated null alone
    heavy = loo_statistics(model, aligned, random_state=rng, level=level, tails=AUTO_HEAVY_TAILS,
                           null_scale=heavy_null, **{**options, "confirm_smoothing": None}).reindex(table.index)
    gate = level / len(table)
    use = table["heavy-tail test p-value"].values < TAIL_TEST_LEVEL
    table["typicality p-value (Gaussian null)"] = table["typicality p-value"].values
    for key in ("distance p-value", "residual p-value", "typicality p-value"):
        table[key] = np.where(use, _confirmed(table[key].values, heavy[key].values, gate), table[key].values)
    table["typicality p-value (heavy-tailed null)"] = heavy["typicality p-value"].values
    table.attrs["tails"] = "auto"
    table.attrs["heavy-tailed null"] = float(AUTO_HEAVY_TAILS)
    table.attrs["heavy-tail test level"] = float(TAIL_TEST_LEVEL)
    table.attrs["heavy-tailed sets"] = int(use.sum())
    _merge_notes(table, heavy)
    return table


def _auto_null(n_sequences, tails, n_bootstrap, level):
    """The null ``null_scale="auto"`` stands for (module docstring, items 13 and 16).

    Examples
    --------
    >>> _auto_null(11, "gaussian", 999, 0.05), _auto_null(30, "gaussian", 999, 0.05)
    ('data+members', 'members+data')
    >>> _auto_null(100, "gaussian", 999, 0.05), _auto_null(11, 3.0, 999, 0.05), _auto_null(30, 3.0, 999, 0.05)
    ('members', 'data', 'members+data')
    """
    if tails != "gaussian":
        # the members' own null is Gaussian in log scale, so with tails= the heavy-tailed simulated
        # null makes every flag; from 20 sequences the members' null gives the body (item 20)
        many = n_sequences >= MEMBERS_NULL_FROM and _can_flag(n_bootstrap, level, n_sequences)
        return "members+data" if many else "data"
    if n_sequences < MEMBERS_NULL_FROM:
        return "data+members"
    # the simulated null can confirm a flag only if its smallest p-value lies below level / K
    return "members+data" if _can_flag(n_bootstrap, level, n_sequences) else "members"


def _can_flag(n_bootstrap, level, n_sequences):
    """Whether a simulated null's smallest p-value, ``1/(n_bootstrap + 1)``, lies below the first
    family-wise threshold ``level / K`` (if not, no sequence it judges can be flagged)."""
    return 1.0 / (n_bootstrap + 1) < level / n_sequences


def _p_values(d2, ratio, nulls, n_bootstrap, rng, tails, null_scale, gate=0.0):
    """Every member's p-values against one simulated null (``tails``): distance, residual and
    their min-P combination (module docstring, items 7 and 11). With ``"A+B"``, A's p-values,
    and below ``gate`` (the first Holm threshold, ``level / K``) the larger of A's and B's: a
    flag needs both nulls (item 16)."""
    if null_scale == "both":  # the larger p-value everywhere: "data+members" confirmed at every level
        null_scale, gate = "data+members", np.inf
    if "+" in null_scale:
        body = _p_values(d2, ratio, nulls, n_bootstrap, rng, tails, "data")
        members = _p_values(d2, ratio, nulls, n_bootstrap, rng, tails, "members")
        if null_scale == "members+data":  # the simulated columns stay the simulated null's
            body, members = members, body
            for key in ("typicality p-value (model null)", "null widened by"):
                body[key] = members[key]
        for key in ("distance p-value", "residual p-value", "typicality p-value"):
            body[key] = _confirmed(body[key], members[key], gate)
        return body
    if null_scale == "members":  # nothing simulated: see _members_p_values
        p_d, p_r, combined = _members_p_values(d2, ratio)
        return {"distance p-value": p_d, "residual p-value": p_r,
                "typicality p-value (model null)": np.full(len(d2), np.nan), "typicality p-value": combined,
                "null widened by": np.full(len(d2), np.nan)}
    d2_b, ratio_b = _simulated_null(nulls, n_bootstrap, rng, tails)

    def tail(values, null):
        return (1 + (null[None, :] >= values[:, None]).sum(1)) / (n_bootstrap + 1)

    # the null's scale checked against the data: the sequences' own statistics, judged one by one,
    # are (under homogeneity) draws from the null. When their median lies above the null's --
    # the alignment adds variation the Gaussian model of the population does not have -- the null
    # is widened by that factor (never narrowed: a population that looks more alike than the model
    # says is not evidence against anyone). The median: one atypical sequence barely moves it.
    # Each part is checked on its own; scaling a null does not change its draws' order.
    def widen(observed, null):
        if null_scale != "data":
            return 1.0
        # the median, and the upper quantiles that at least 3 members lie above (so that one
        # atypical member cannot move them): 0.75 from 12 members, 0.9 from 30 (item 12)
        # a heavy-tailed null (tails=ν) is checked at the median only: its upper quantiles are
        # what the tails are for, and matching them too made it conservative (item 9)
        quantiles = [u for u in WIDEN_QUANTILES
                     if u == 0.5 or (tails == "gaussian" and (1 - u) * len(observed) >= 3 - 1e-9)]
        return max([float(np.quantile(observed, u) / max(float(np.quantile(null, u)), 1e-300))
                    for u in quantiles] + [1.0])

    model_p = _min_p(tail(d2, d2_b), tail(ratio, ratio_b), d2_b, ratio_b)
    w_d, w_r = widen(d2, d2_b), widen(ratio, ratio_b)
    wide_d, wide_r = d2_b * w_d, ratio_b * w_r
    p_d, p_r = tail(d2, wide_d), tail(ratio, wide_r)
    return {"distance p-value": p_d, "residual p-value": p_r,
            "typicality p-value (model null)": model_p,
            "typicality p-value": _min_p(p_d, p_r, d2_b, ratio_b),
            "null widened by": np.full(len(d2), max(w_d, w_r))}


def _leave_one_out_moments(x):
    """Mean and SD (ddof 1) of ``x`` without each of its entries, and the others' count."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    m = (x.sum() - x) / (n - 1)
    ss = ((x - x.mean()) ** 2).sum() - n / (n - 1) * (x - x.mean()) ** 2  # the others' sum of squares
    return m, np.sqrt(np.maximum(ss, 0.0) / (n - 2)), n - 1


def _members_p_values(d2, ratio):
    """``null_scale="members"``: each part judged against the *other members'* own statistics.

    Under homogeneity the members' statistics are draws from one null, and that null includes
    everything the alignment does to them (which the simulated population lacks). In log scale
    they are close to normal (Gaussian populations of 30 through ``dm.align``: pooled skewness
    -0.15 and 0.00, excess kurtosis -0.08 and -0.04, for the distance and the residual), so
    member ``k``'s log statistic is judged by the prediction interval of a normal sample: with the
    others' mean ``m`` and SD ``s`` (``n`` others), ``t = (x_k - m) / (s sqrt(1 + 1/n))`` is
    Student's ``t`` with ``n - 1`` degrees of freedom, exactly, for a normal sample. The judged
    member takes no part in its own reference, so a planted outlier does not widen it.
    The two parts are combined by min-P as with the simulated null, the smaller p-value judged
    against two correlated uniform p-values (a Gaussian copula with the others' correlation of
    the two log statistics). Returns the parts' and the combined p-values.
    """
    logs = [np.log(np.maximum(np.asarray(v, dtype=float), 1e-300)) for v in (d2, ratio)]
    parts = []
    for x in logs:
        m, s, n = _leave_one_out_moments(x)
        s = np.maximum(s, 1e-9 * (np.abs(m) + 1.0))  # constant statistics: no evidence either way
        parts.append(st.t.sf((x - m) / (s * np.sqrt(1 + 1 / n)), n - 1))
    p_d, p_r = parts
    smallest = np.minimum(p_d, p_r)
    rho = np.zeros(len(smallest))
    for k in range(len(smallest)):  # the others' correlation of the two log statistics
        a, b = (np.delete(x, k) - np.delete(x, k).mean() for x in logs)
        norm = np.sqrt((a @ a) * (b @ b))
        rho[k] = (a @ b) / norm if norm > 0 else 0.0
    rho = np.clip(rho, -0.999, 0.999)
    # P(min(U1, U2) <= m) = 1 - Φ2(z, z; ρ), z = Φ⁻¹(1 - m), and Φ2(z, z; ρ) = Φ(z) - 2 T(z, a)
    # with Owen's T and a = sqrt((1 - ρ)/(1 + ρ))
    z = st.norm.isf(smallest)
    both_above = st.norm.cdf(z) - 2.0 * owens_t(z, np.sqrt((1.0 - rho) / (1.0 + rho)))
    combined = np.clip(np.maximum(1.0 - both_above, smallest), 0.0, 1.0)
    return p_d, p_r, combined


def _min_p(p_distance, p_residual, d2_b, ratio_b):
    """Min-P combination: the smaller of a member's two p-values, judged against the smaller of
    each null draw's own two (a draw's tail among the draws, itself counted once as an observed
    value is), so that either part alone can flag and the result is still a p-value."""
    def own(null):
        return (len(null) - np.searchsorted(np.sort(null), null, side="left")) / len(null)

    smallest_b = np.minimum(own(d2_b), own(ratio_b))
    observed = np.minimum(p_distance, p_residual)
    return (1 + (smallest_b[None, :] <= observed[:, None]).sum(1)) / (len(d2_b) + 1)


def _isotropic_rows(rng, b, rows, dims):
    """``rows`` independent N(0, I_dims) rows, in a basis of their own span when ``dims > rows``.

    Every statistic here depends on the rows only through their inner products. For
    ``dims > rows`` the rows' Gram matrix is Wishart(``dims``), which a lower-triangular
    ``rows x rows`` matrix reproduces exactly (Bartlett decomposition: ``χ²_{dims-i}`` on the
    diagonal, standard normal below): the same distribution with ``rows`` columns instead of
    ``dims`` (up to 200). (Every statistic is invariant to rotations of the columns.)
    """
    if dims <= rows:
        return rng.standard_normal((b, rows, dims))
    a = np.tril(rng.standard_normal((b, rows, rows)), -1)
    idx = np.arange(rows)
    a[:, idx, idx] = np.sqrt(rng.chisquare(dims - idx, (b, rows)))
    return a


def _simulated_null(nulls, n_draws, rng, tails):
    """Draws of (D², Q/Q̄) for one new sequence against ``n`` simulated training sequences."""
    sizes = {len(v) for v, *_ in nulls}
    width = min(sizes)
    honest = np.median(np.array([v[:width] for v, *_ in nulls]), axis=0)
    g = float(np.median([g for _, g, _, _, _ in nulls]))
    hh = float(np.median([h for _, _, h, _, _ in nulls]))
    n = int(np.median([n for *_, n, _ in nulls]))
    qk = int(np.median([q for *_, q in nulls]))
    unique = int(min(max(round(hh), 1), _MAX_UNIQUE)) if g > 0 else 0
    g_unique = g * hh / unique if unique else 0.0
    d = len(honest)
    d2_b, ratio_b = [], []
    with threadpool_limits(1):  # many small SVDs: one BLAS thread is faster (and spares the machine)
        for start in range(0, n_draws, 250):  # in blocks: bounded memory for large populations
            b = min(250, n_draws - start)
            var_unique, var_shared = _predictive_scales(g_unique, hh, honest, n, b, rng, tails)
            sim = np.empty((b, n + 1, d + min(unique, n + 1)))
            # heavy tails (tails=ν): every speaker's effect along every shared direction its own
            # Student t (a scale per coordinate, item 9); the unique variation stays Gaussian
            shared = rng.standard_normal((b, n + 1, d)) * _tail_scales(tails, (b, n + 1, d), rng)
            sim[:, :, :d] = shared * np.sqrt(var_shared)
            sim[:, :, d:] = _isotropic_rows(rng, b, n + 1, unique) * np.sqrt(var_unique)
            d2, q_b, level_b = _in_span_stats(sim[:, 1:], sim[:, 0], qk, level=True)
            d2_b.append(d2)
            ratio_b.append(q_b / np.maximum(level_b, 1e-300))
    return np.concatenate(d2_b), np.concatenate(ratio_b)


def typicality(model, aligned, level=0.05, correction="holm", n_bootstrap=999, random_state=0, modes="model",
               realign="auto", tails="gaussian", null_scale="auto", rate_floor=0.45,
               realign_step_pattern="auto", realign_smoothing=None, confirm_smoothing="auto"):
    """Typicality of every sequence's dynamics, with a correction for testing many.

    Parameters
    ----------
    model : DynamicsModel
    aligned : xarray.Dataset
    level : float
        Flag a sequence as atypical when its corrected p-value is at most ``level``.
    correction : {"holm", "bonferroni", "fdr_bh", "none"}
        Family-wise (Holm, Bonferroni) or false-discovery-rate (Benjamini-Hochberg) correction.
    n_bootstrap : int
    random_state : int
    modes : "model", "all" or int
        Modes of the distance (see :func:`loo_statistics`); by default the model's. A sequence
        atypical in a direction the kept modes miss shows in the residual instead.
    realign : "auto" or bool
        Judge each sequence on a time base made without it (default when ``aligned`` was made
        by ``dm.align``; see :func:`loo_statistics`).
    tails : "gaussian", "auto" or float
        Tails of the simulated null population, or "auto": the t3 null must also agree where
        the other sequences look heavy-tailed (see :func:`loo_statistics`).
    null_scale : {"auto", "data+members", "members+data", "both", "members", "data", "model"}
        The null each part is judged against (see :func:`loo_statistics`); by default the
        simulated null widened by the data below 20 sequences and the other members' own
        statistics from 20, each confirmed by the other below ``level / K``.
    rate_floor : float or None
        See :func:`loo_statistics`.
    realign_step_pattern : str or None
        The re-alignment's DTW step pattern (see :func:`loo_statistics`); "auto":
        ``"symmetricP1"``, or ``dm.align``'s with ``tails=``.
    realign_smoothing : int or None
        The smoothing (frames) of the features the re-alignment compares (see
        :func:`loo_statistics`); None: ``dm.align``'s.
    confirm_smoothing : "auto", int or None
        The smoothing of a second re-alignment that must agree where a flag is made (see
        :func:`loo_statistics`); "auto": 9 frames from 20 to 49 sequences, none otherwise.

    Returns
    -------
    dynmodel.dynamics.results.TypicalityResults

    Examples
    --------
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=7, seed=2)
    >>> result = typicality(DynamicsModel(n_modes=2), aligned, n_bootstrap=99)
    >>> result.atypical()
    []
    """
    from .results import TypicalityResults

    level = check_range("level", level, low=0, high=1, low_inclusive=False, high_inclusive=False)
    check_option("correction", correction, CORRECTIONS)
    table = loo_statistics(model, aligned, n_bootstrap=n_bootstrap, random_state=random_state, modes=modes,
                           realign=realign, tails=tails, null_scale=null_scale, rate_floor=rate_floor,
                           realign_step_pattern=realign_step_pattern, level=level,
                           realign_smoothing=realign_smoothing, confirm_smoothing=confirm_smoothing)
    p = table["typicality p-value"].values
    if (correction in ("holm", "bonferroni") and table.attrs.get("null_scale") != "members"
            and not _can_flag(n_bootstrap, level, len(p))):
        from ..exceptions import ATTR, QualityWarning, recorded_warnings, warn

        note = recorded_warnings(warn(QualityWarning(
            f"no sequence can be flagged: with n_bootstrap={n_bootstrap} simulated draws the smallest "
            f"p-value is {1 / (n_bootstrap + 1):.2g}, above the first {correction.title()} threshold level/K = "
            f"{level:g}/{len(p)} = {level / len(p):.2g}. Use n_bootstrap >= {int(np.ceil(2 * len(p) / level))}."),
            xr.Dataset(), stacklevel=2))
        table.attrs[ATTR] = "\n".join([x for x in [table.attrs.get(ATTR, "")] if x] + note)
    corrected = p if correction == "none" else multipletests(p, alpha=level, method=correction)[1]
    table["corrected p-value"] = corrected
    table[f"atypical at {100 * level:g} %"] = corrected <= level
    from .results import explain_typicality

    table["in plain words"] = explain_typicality(table, level)
    return TypicalityResults(table=table, level=float(level), correction=correction,
                             n_bootstrap=int(n_bootstrap), random_state=random_state,
                             params=model.get_params(), reference=str(aligned.attrs.get("reference", "")),
                             realigned=bool(table.attrs.get("realigned", False)), tails=str(tails))
