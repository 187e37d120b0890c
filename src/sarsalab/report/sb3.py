"""Reports of ``modern`` and ``modern-search`` (placeholder)."""


def collect(exp, store, *, runs, trials, base_seed=0):
    raise NotImplementedError


summary = write_report = format_table = collect
