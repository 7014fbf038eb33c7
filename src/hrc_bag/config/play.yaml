# Defaults of `ros2 run hrc_bag play` (`play --help` describes each).
/**:
  ros__parameters:
    bag: ""                  # bag folder or .mcap file (or give it as the first argument)
    rate: 1.0                # playback rate factor (2 = twice as fast)
    topics: []               # topics to play ([] and regex "" = all)
    regex: ""                # also play topics matching this Python regular expression
    exclude: ""              # never play topics matching this regular expression
    remap: []                # FROM:=TO topic renames, e.g. ['/human/hand:=/replay/hand']
    start_offset_s: 0.0      # skip this many seconds from the bag's start
    loop: false              # play again from the start when done (until SIGINT)
    clock_hz: 0.0            # publish /clock (bag time) at this rate during playback (0 = off)
    wait_for_subscribers: 0  # before playing, wait until every played topic has this many
    wait_timeout_s: 10.0     # give up waiting for subscribers after this long (then play)
    delay_s: 0.0             # s to wait after creating the publishers, before the first message
    depth: 1000              # publisher history depth (KEEP_LAST)
