"""acrv_sim: the ACRV capsule's simulator and everything around the flight software.

The parts, from the bottom up; a part imports only parts below it (and acrv_gnc, the flight
software, which never imports acrv_sim):

    errors       one-line user errors (every part)
    terminal     the progress line of the long commands
    files        output locations checked before a command starts; files written whole
    config       scenario files and run configurations (read, merge, --set, validate) and the
                 frozen records they produce (config.scenario.Scenario, config.run_config.RunConfig)
    analysis     the run summary and its statistics (pure numpy)
    models       plant physics (gravity, atmosphere, aerodynamics, RCS, rigid body, the 6-DOF
                 PlantCore built from a Scenario), the 3-DOF point mass and the
                 reference-trajectory design built on it
    campaigns    dispersions: Monte Carlo draws and how they are applied; campaign files, batches,
                 the campaign's statistics
    recording    rosbag2 bags (write, read, repair, replay), the flight log read back from a bag,
                 what is made of it (report figures, viz.mcap, pandas tables), the replay comparison
    engines      how a run is flown: in-process (all tasks in one loop), as ROS 2 processes (the
                 runner, its DDS profile, domain locks, shared-memory cleanup), or a Monte Carlo
                 campaign's batches on Dask (montecarlo)
    nodes        the plant, recorder and replay-plant ROS 2 nodes (processes the runner starts)
    commands     ./acrv's commands, one module each, and the shell they share (exit statuses,
                 one-line errors, the domain lock)
    api, cli     the two entry points: the notebook API and ./acrv's top-level parser

tests/acrv_sim/test_layout.py checks these directions on every module's imports.
"""

# Imported first for its side effect: numba's compile cache keyed on the sources of both
# packages (acrv_gnc.compile_cache), set before any kernel module here imports numba.
import acrv_gnc as _acrv_gnc  # noqa: F401
