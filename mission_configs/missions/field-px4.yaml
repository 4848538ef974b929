# Three PX4 quadcopters on GPS in a field, reached the way PX4 SITL instances are (UDP 14540+i).
# Each vehicle's local frame starts at its own EKF origin; the GCS places them all in the
# mission frame through the `site:` origin (docs/operator-guide.md, "Flying outdoors").
# To fly your own field: set `site:` to a point on its ground (lat, lon, ground altitude AMSL),
# the starts to where the vehicles stand, and the links to your radios. Nothing else.
fileversion: 1
name: field-px4
site:
  kind: outdoor
  # PX4 SITL's default home (Zurich); put your field's origin here.
  lat_deg: 47.397742
  lon_deg: 8.545594
  alt_amsl_m: 488.0
world:
  arena: {north: [-15.0, 35.0], east: [-15.0, 20.0], ceiling: 10.0}
  # A tree beside the path: the swarm keeps clear of it (obstacles as indoors).
  obstacles:
    - {kind: cylinder, center: [14.0, -7.0], radius: 1.0, height: 8.0}
  path:
    waypoints: [[2.0, 3.8], [27.0, 3.8]]
    speed: 1.0
# Three vehicles standing 3.8 m apart along east (where PX4 SITL instances 0-2 start with
# PX4_HOME_LON stepped by 0.00005 deg). Starts may be on the map or [north, east] in metres.
# The simulated vehicles are configured as docs/operator-guide.md says real ones must be
# (`gcs check` audits exactly these parameters before every flight).
vehicles:
  alpha: {autopilot: px4, link: "udpin:127.0.0.1:14540", sysid: 1,
    start: {lat_deg: 47.397742, lon_deg: 8.545594},
    sim: &sim {params: {COM_OBL_RC_ACT: 4, COM_RC_IN_MODE: 4, COM_RCL_EXCEPT: 4, COM_LOW_BAT_ACT: 2}}}
  bravo: {autopilot: px4, link: "udpin:127.0.0.1:14541", sysid: 2,
    start: {lat_deg: 47.397742, lon_deg: 8.545644}, sim: *sim}
  charlie: {autopilot: px4, link: "udpin:127.0.0.1:14542", sysid: 3,
    start: {lat_deg: 47.397742, lon_deg: 8.545694}, sim: *sim}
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
