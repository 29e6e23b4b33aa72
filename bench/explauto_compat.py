"""Aliases explauto 1.4.0 still uses and current Python and numpy removed
(collections ABCs moved to collections.abc in 3.10; numpy 1.24 and 2.0
dropped np.float, np.int, np.product, …). Import before explauto."""
import collections
import collections.abc
import warnings

for _n in ("MutableMapping", "Mapping", "Sequence", "Iterable", "Callable", "MutableSet", "MutableSequence"):
    if not hasattr(collections, _n):
        setattr(collections, _n, getattr(collections.abc, _n))

import numpy as np

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    for _n, _v in (("float", float), ("int", int), ("bool", bool), ("object", object), ("complex", complex),
                   ("product", np.prod), ("cumproduct", np.cumprod), ("alltrue", np.all), ("sometrue", np.any),
                   ("float_", np.float64), ("NaN", np.nan), ("Inf", np.inf)):
        if not hasattr(np, _n):
            setattr(np, _n, _v)
