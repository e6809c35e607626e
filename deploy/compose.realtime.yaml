# Real-time limits for ckcmd under deploy/compose.yaml, on a lab PC whose Docker engine
# can grant them. A container cannot get more than dockerd's own hard limits; where
# those are lower (RLIMIT_RTPRIO 0 is common), `up` fails with "error setting rlimits",
# which is why these are not in compose.yaml itself:
#   docker compose -f deploy/compose.yaml -f deploy/compose.realtime.yaml up -d
services:
  ckcmd:
    ulimits:
      rtprio: 95
      memlock: -1
