"""Monte Carlo campaigns. `dispersions`: the per-case draws and how the plant and navigation apply
them; `campaign`: a campaign's configuration and directory (and the DIR:INDEX case specs of
./acrv run --case); `batches`: the batch files and the case table; `campaign_report`: the
statistics, sensitivity table and figures; `montecarlo`: the command, flying the batches on Dask
through the in-process engine (the only module here above the engines).
"""
