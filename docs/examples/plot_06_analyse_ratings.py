"""
Analyse the ratings that come back
==================================

A ratings file has one row per trial: ``participant``, ``speaker``, ``manipulation``, ``level``,
``rating``. :func:`dynmodel.ratings.fit_ratings_model` fits a linear mixed model of the rating
on the manipulation level with crossed random effects of participants and speakers — what
``lme4::lmer`` fits in R. The ratings here are **simulated** (a known effect of 0.6 per level),
so we can see the model recover it.
"""

from dynmodel import ratings
from dynmodel.report.figures.ratings import plot_ratings_by_level

table = ratings.simulate_ratings(n_participants=24, speakers=["s1", "s2", "s3", "s4", "s5", "s6"], seed=3)
table.head()

# %%
# The level as a slope (rating points per unit of α) and as a factor (each level against the lowest)
per_unit = ratings.fit_ratings_model(table, level="linear")
print(per_unit.summary())

# %%
# Mean rating per level with a 95 % interval over participants, one thin line per speaker
fig = plot_ratings_by_level(table)
