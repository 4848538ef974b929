# Three ArduPilot Copter quadcopters on GPS in a field, served the way ArduPilot SITL
# instances are (TCP 5760+10i).
# Each vehicle's local frame starts at its own EKF origin; the GCS places them all in the
# mission frame through the `site:` origin (docs/operator-guide.md, "Flying outdoors").
# To fly your own field: set `site:` to a point on its ground (lat, lon, ground altitude AMSL),
# the starts to where the vehicles stand, and the links to your radios. Nothing else.
fileversion: 1
name: field-ardupilot
site:
  kind: outdoor
  # ArduPilot SITL's default home (CMAC, Canberra); put your field's origin here.
  lat_deg: -35.363261
  lon_deg: 149.165230
  alt_amsl_m: 584.0
world:
  arena: {north: [-15.0, 35.0], east: [-15.0, 20.0], ceiling: 10.0}
  # A tree beside the path: the swarm keeps clear of it (obstacles as indoors).
  obstacles:
    - {kind: cylinder, center: [14.0, -7.0], radius: 1.0, height: 8.0}
  path:
    waypoints: [[2.0, 4.5], [27.0, 4.5]]
    speed: 1.0
# Three vehicles standing 4.5 m apart along east (where ArduPilot SITL instances 0-2 start with
# --custom-location stepped by 0.00005 deg of longitude). Starts may be on the map or
# [north, east] in metres. The simulated vehicles are configured as docs/operator-guide.md says
# real ones must be (`gcs check` audits exactly these parameters before every flight).
vehicles:
  alpha: {autopilot: ardupilot, link: "tcp:127.0.0.1:5760", sysid: 1,
    start: {lat_deg: -35.363261, lon_deg: 149.165230},
    sim: &sim {params: {FENCE_ACTION: 2, BATT_FS_LOW_ACT: 1, BATT_FS_CRT_ACT: 1, BATT_LOW_VOLT: 14.4, BATT_CRT_VOLT: 14.0}}}
  bravo: {autopilot: ardupilot, link: "tcp:127.0.0.1:5770", sysid: 2,
    start: {lat_deg: -35.363261, lon_deg: 149.165280}, sim: *sim}
  charlie: {autopilot: ardupilot, link: "tcp:127.0.0.1:5780", sysid: 3,
    start: {lat_deg: -35.363261, lon_deg: 149.165330}, sim: *sim}
flight:
  altitude: 3.0
  rate_hz: 20
  formup_radius: 4.0
# GPS puts a vehicle within a metre or two: the swarm keeps wider spacing than indoors, and
# the hard separation leaves room to brake (the filter stops closing motion only inside it).
swarm:
  boids: {d0: 3.0, d_com: 10.0}
safety:
  min_separation: 2.0
  geofence_margin: 1.0
