"""Runs on disk: the rosbag2 writer/reader (`bag`), repair of an unfinished bag (`bag_repair`), the
flight log read back from a bag (`flight_log`), and the replay commands (`replay`, publishing a
bag; `fsw_replay`, the flight software against a recorded run, which starts a run through the
engines). May import config and analysis; only `fsw_replay` imports engines.
"""
