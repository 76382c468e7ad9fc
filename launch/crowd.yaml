# 20 agents on one terrain, planned by two sharded planner processes (shard 0/2 and 1/2 split
# the agents by a CRC-32 of their ids), one gait generator for all of them.
#   footfall launch launch/crowd.yaml rate:=0 --exit-when-done --summary
description: a crowd of 20 agents side by side, two planner shards
args:
  scenario: fig10a            # a straight course, so parallel paths cross the same ground
  terrain: ""                 # or a terrain file; wins if given
  agents: 20
  spacing_m: 0.5              # lateral distance between neighbouring agents' paths
  rate: 1.0
external: [nav/path]
nodes:
  - name: terrain
    node: terrain
    params: {scenario: "{scenario}", terrain: "{terrain}", agents: "{agents}", agent_spacing_m: "{spacing_m}"}
    required: true
  - name: planner_0
    node: footstep_planner
    params: {shard: 0/2}
    respawn: true
  - name: planner_1
    node: footstep_planner
    params: {shard: 1/2}
    respawn: true
  - name: gait_generator
    node: gait_generator
    params: {rate: "{rate}"}
    required: true
