"""Monte Carlo campaigns: the per-case dispersion draws and how the plant and navigation apply
them (`dispersions`), and the campaign command on Dask (`montecarlo`, a command). `dispersions`
may import models and config; `montecarlo` also engines and analysis.
"""
