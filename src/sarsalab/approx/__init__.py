"""Function approximators.  They know nothing about rules: they store values, compute
gradients and apply ``w += delta_new * g + delta_old * e_old; e_old = f * (e_old + g)``
(see :mod:`sarsalab.rules`)."""
