# The node's parameters: type, description and validation (hrc_common.params, after
# generate_parameter_library); the shipped values are in the node's config/<node>.yaml.

output:
  type: str
  description: bag folder to create
  constraint: a folder path; '' = rosbag2_<UTC time> in the working directory

topics:
  type: list
  description: topics to record
  constraint: topic names; [] and regex '' = all topics

regex:
  type: str
  description: also record topics matching this Python regular expression
  constraint: a Python regular expression; '' = none

exclude:
  type: str
  description: never record topics matching this regular expression
  constraint: a Python regular expression; '' = none

include_hidden:
  type: bool
  description: also record hidden topics (a name part starting with '_')

discovery_period_s:
  type: float
  description: s between topic discovery passes
  range: [0.01, 3600.0]

chunk_size:
  type: int
  description: 'MCAP chunk size, bytes (small: a killed recorder loses less)'
  range: [1024, 2147483647]

compression:
  type: str
  description: chunk compression
  choices: [zstd, lz4, none]

flush_period_s:
  type: float
  description: s between forced chunk flushes (and metadata.yaml updates)
  range: [0.01, 3600.0]

max_duration_s:
  type: float
  description: stop after this many seconds (0 = until SIGINT/SIGTERM)
  range: [0.0, 10000000.0]

status_period_s:
  type: float
  description: s between progress log lines (0 = off)
  range: [0.0, 3600.0]

drain_batch:
  type: int
  description: most queued messages of a topic taken per executor wake-up (0 = one)
  range: [0, 1000000]

overwrite:
  type: bool
  description: replace the .mcap and metadata.yaml of an existing output folder
