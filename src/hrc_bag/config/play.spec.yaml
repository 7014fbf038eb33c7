# The node's parameters: type, description and validation (hrc_common.params, after
# generate_parameter_library); the shipped values are in the node's config/<node>.yaml.

bag:
  type: str
  description: bag folder or .mcap file (or give it as the first argument)
  constraint: a path; '' = the first argument

rate:
  type: float
  description: playback rate factor (2 = twice as fast)
  range: [0.001, 1000.0]

topics:
  type: list
  description: topics to play
  constraint: topic names; [] and regex '' = all

regex:
  type: str
  description: also play topics matching this Python regular expression
  constraint: a Python regular expression; '' = none

exclude:
  type: str
  description: never play topics matching this regular expression
  constraint: a Python regular expression; '' = none

remap:
  type: list
  description: topic renames
  constraint: FROM:=TO entries, e.g. /human/hand:=/replay/hand

start_offset_s:
  type: float
  description: skip this many seconds from the bag's start
  range: [0.0, 10000000.0]

loop:
  type: bool
  description: play again from the start when done (until SIGINT)

clock_hz:
  type: float
  description: publish /clock (bag time) at this rate during playback (0 = off)
  range: [0.0, 10000.0]

wait_for_subscribers:
  type: int
  description: before playing, wait until every played topic has this many subscribers
  range: [0, 1000]

wait_timeout_s:
  type: float
  description: give up waiting for subscribers after this long (then play anyway)
  range: [0.0, 3600.0]

delay_s:
  type: float
  description: s to wait after creating the publishers, before the first message
  range: [0.0, 3600.0]

depth:
  type: int
  description: publisher history depth (KEEP_LAST)
  range: [1, 1000000]
