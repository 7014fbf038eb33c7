# Defaults of `ros2 run hrc_bag record` (`record --help` describes each).
/**:
  ros__parameters:
    output: ""               # bag folder to create ("" = rosbag2_<UTC time> here)
    topics: []               # topics to record ([] and regex "" = all topics)
    regex: ""                # also record topics matching this Python regular expression
    exclude: ""              # never record topics matching this regular expression
    include_hidden: false    # also record hidden topics (a name part starting with '_')
    discovery_period_s: 0.5  # s between topic discovery passes
    chunk_size: 65536        # MCAP chunk size, bytes (small: a killed recorder loses less)
    compression: "zstd"      # chunk compression: zstd, lz4 or none
    flush_period_s: 1.0      # s between forced chunk flushes (and metadata.yaml updates)
    max_duration_s: 0.0      # stop after this many seconds (0 = until SIGINT/SIGTERM)
    status_period_s: 10.0    # s between progress log lines (0 = off)
    drain_batch: 256         # most queued messages of a topic taken per executor wake-up
    overwrite: false         # replace the .mcap and metadata.yaml of an existing output folder
