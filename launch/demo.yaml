# The whole pipeline with the browser viewer: what `make demo` runs.
#   footfall launch launch/demo.yaml                       # then open http://127.0.0.1:8080/
#   footfall launch launch/demo.yaml scenario:=upstairs port:=8090
description: terrain, planner, gait and the browser viewer on the default course
args:
  scenario: demo_course       # stairs, a turn, a slope and a low obstacle (config/terrains/)
  terrain: ""                 # or a terrain file (spec YAML, heightmap, mesh); wins if given
  rate: 1.0                   # gait pacing, x real time
  agents: 1
  planner: bfp
  port: 8080                  # the viewer's page: http://127.0.0.1:{port}/
include:
  - file: launch/headless.yaml
    args: {scenario: "{scenario}", terrain: "{terrain}", rate: "{rate}", agents: "{agents}", planner: "{planner}"}
nodes:
  - name: visualiser
    node: visualiser
    params: {port: "{port}"}
    nice: 10                  # an observer: on a busy machine the pipeline goes first
