"""./acrv's commands, one module each (run, params, node, design_trajectory, replay with its
--fsw regression replay fsw_replay, report, montecarlo, bag_repair, export): the module's
`register(subparsers, handlers)` adds the command's parser and the function that runs it, which
calls the library parts below (engines, recording, campaigns, analysis, models, config).
`shell` is what every command shares: exit statuses, one-line errors, the domain lock.
acrv_sim.cli collects the registers; acrv_sim.api calls the run function."""
