"""How a run is flown. `inprocess`: the plant and the five flight-software tasks in one loop (the
schedule of acrv_gnc.schedule), batch-capable for campaigns. `runner`: the six nodes and the
recorder as ROS 2 processes (start, supervise, stop, repair), with `dds` (the loopback Fast DDS
profile), `domain_lock`, `shm` (Fast DDS shared-memory cleanup) and `launch_plan` (what
entry.launch.py starts). May import models, config, campaigns, recording and analysis.
"""
