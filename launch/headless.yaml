# The whole pipeline without a viewer: terrain -> footstep_planner -> gait_generator.
#   footfall launch launch/headless.yaml scenario:=upstairs rate:=0 --exit-when-done --summary
description: terrain, planner and gait on one scenario, no viewer
args:
  scenario: demo_course       # a scenario of config/terrains/ (scenario:=upstairs)
  terrain: ""                 # or a terrain file: spec YAML, heightmap, mesh (wins if given)
  rate: 1.0                   # gait pacing, x real time; 0 = as fast as possible
  agents: 1                   # agents walking the scenario's path (a0, a1, ...)
  planner: bfp                # bfp (the paper's search) or exact
  use_sim_time: false         # true: nodes follow the `clock` topic (a replay with --clock)
external: [nav/path]          # path requests come from outside (footfall.client, the viewer)
nodes:
  - name: terrain
    node: terrain
    params: {scenario: "{scenario}", terrain: "{terrain}", agents: "{agents}", use_sim_time: "{use_sim_time}"}
    required: true
  - name: footstep_planner
    node: footstep_planner
    params: {kind: "{planner}", use_sim_time: "{use_sim_time}"}
    respawn: true
  - name: gait_generator
    node: gait_generator
    params: {rate: "{rate}", use_sim_time: "{use_sim_time}"}
    required: true
