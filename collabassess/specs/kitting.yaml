# yaml-language-server: $schema=../schema/collabassess.schema.json
#
# Two single-arm robots fill a kit in parallel lanes: each picks two parts into
# the kit tray and checks each pick with the cell camera (a detection action; a
# failed check means the part is fished out of the tray: 12 s of
# troubleshooting).  Meanwhile the person labels the tray and fetches the next
# empty one.  The checks of both lanes and the person's task meet at coordination
# products: each check is on a checkpoint, though they end at different times.  Both robots
# go home at a coordination product where the person takes the tray; the person
# then inspects the kit (a detection action: a bad kit is reworked) while the
# robots move to their bins for the next kit, and passes it on.
#
# Strategy CAM2 adds a second camera at the tray: 8,000 EUR up front and a
# 40 EUR/month service contract.  It sees the parts from a second angle, so the
# pick checks fail half as often and the inspection finds fewer bad kits.
# Does the camera pay, and how fast?
#
#   collabassess evaluate specs/kitting.yaml --rank-by npv
#   collabassess whatif specs/kitting.yaml --strategy CAM2
version: 1
task:
  name: kitting
  goal: A kit of four parts, checked and inspected, passed on to assembly.
  initial_state: Parts in their bins, an empty kit tray in the fixture.
  final_state: A complete, inspected kit on the outfeed.
agents:
  R1: {type: robot, name: Left kitting robot, manipulators: [arm], sensors: [camera],
       cost_per_second: 0.0015, investment: 35000}
  R2: {type: robot, name: Right kitting robot, manipulators: [arm], sensors: [camera],
       cost_per_second: 0.0015, investment: 35000}
  OP: {type: human, name: Kitting operator, cost_per_hour: 32.4}
actions:
  setup:  {kind: setup, time: 2.0, name: "Tray in the fixture, robots at their bins"}
  refill: {kind: troubleshooting, time: 12.0, name: Fish the part out of the tray}
  R1_Pick_A:  {time: 2.6, name: R1 picks part A into the tray}
  R1_Check_A: {time: 0.6, success: 0.98, detection: true, rework_cost_per_failure: 0.15}
  R1_Pick_B:  {time: 1.8, name: R1 picks part B into the tray}
  R1_Check_B: {time: 0.6, success: 0.975, detection: true, rework_cost_per_failure: 0.15}
  R1_Home:    {time: 1.2}
  R1_To_Bins: {time: 1.0, name: R1 moves to its bins for the next kit}
  R2_Pick_C:  {time: 1.9, name: R2 picks part C into the tray}
  R2_Check_C: {time: 0.6, success: 0.98, detection: true, rework_cost_per_failure: 0.15}
  R2_Pick_D:  {time: 2.9, name: R2 picks part D into the tray}
  R2_Check_D: {time: 0.6, success: 0.97, detection: true, rework_cost_per_failure: 0.15}
  R2_Home:    {time: 0.8}
  R2_To_Bins: {time: 1.0, name: R2 moves to its bins for the next kit}
  OP_Label:   {time: 1.2, name: The person labels the tray}
  OP_Fetch:   {time: 1.6, name: The person fetches the next empty tray}
  OP_Take:    {time: 0.5, name: The person takes the filled tray}
  Inspect:    {time: 4.0, success: 0.985, detection: true, rework_cost_per_failure: 1.8,
               name: The person inspects the kit}
  Pass_On:    {time: 1.5, name: The person passes the kit on}
task_plans:
  kitting:
    name: Two robots kit in parallel, a person inspects
    agents: [R1, R2, OP]
    pattern: hrc-direct
    lanes:
      R1: [R1_Pick_A, R1_Check_A, R1_Pick_B, R1_Check_B, R1_Home, R1_To_Bins]
      R2: [R2_Pick_C, R2_Check_C, R2_Pick_D, R2_Check_D, R2_Home, R2_To_Bins]
      OP: [OP_Label, OP_Fetch, OP_Take, Inspect, Pass_On]
    coordination:
      - [R1_Check_A, R2_Check_C, OP_Label]
      - [R1_Check_B, R2_Check_D, OP_Fetch]
      - [R1_Home, R2_Home, OP_Take]
      - [R1_To_Bins, R2_To_Bins, Inspect]
    factors: [CAM2]
strategies:
  CAM2:
    name: Second camera at the tray
    investment: 8000
    cost_per_period: 40
    effects:
      - {change: R1_Check_A, failure_scale: 0.5}
      - {change: R1_Check_B, failure_scale: 0.5}
      - {change: R2_Check_C, failure_scale: 0.5}
      - {change: R2_Check_D, failure_scale: 0.5}
      - {change: Inspect, failure_scale: 0.8}
# A period is a month of one shift (160 h); the interest is per month.
economics: {profit_per_product: 0.9, interest_rate: 0.006, periods: 36, currency: EUR}
# Robot motions vary little; the person's handling more.
defaults: {cv: 0.3}
