# The thesis's test environment (appendix B): four floors stacked as terraces, one slide, ramps
# (ramp_air ends in the air beyond the top terrace), borders, static droplets. Metres, degrees.
# Level frame: x to the right, y forward (the terraces step down toward +y), z up.
name: thesis
gravity: 9.80665
defaults: {contact_angle_deg: 90, friction: 0.03}
droplet: {on: floor_4, at: [11.0, 2.0], radius: 0.5}

solids:
  # Terraces: each floor is a box 1 m thick standing on the one below; the top one is floor_4.
  - {name: floor_1, kind: floor, min: [0, 0, -0.5], max: [20, 48, 0], contact_angle_deg: 70}
  - {name: floor_2, kind: floor, min: [0, 0, 0], max: [20, 36, 1], contact_angle_deg: 85}
  - {name: floor_3, kind: floor, min: [0, 0, 1], max: [20, 24, 2], contact_angle_deg: 95}
  - {name: floor_4, kind: floor, min: [0, 0, 2], max: [20, 12, 3], contact_angle_deg: 100}

  # Ramps: ramp_air climbs 10 deg from the top floor and ends 1.9 m past its edge, over floor_3;
  # ramp_short ends in the air over the top floor; ramp_link leads from floor_3 up to floor_4.
  - {name: ramp_air, kind: ramp, start: [14, 8, 3], heading_deg: 90, slope_deg: 10,
     length: 6, width: 2, thickness: 0.2, contact_angle_deg: 80, friction: 0.04}
  - {name: ramp_short, kind: ramp, start: [9.5, 8, 3], heading_deg: 90, slope_deg: 12,
     length: 2.5, width: 2, thickness: 0.2, contact_angle_deg: 80, friction: 0.04}
  - {name: ramp_link, kind: ramp, start: [17, 17, 2], heading_deg: 270, slope_deg: 11.309932,
     length: 5.0990195, width: 2, thickness: 0.2, contact_angle_deg: 80, friction: 0.04}

  # The slide: from the front edge of floor_3 down 20 deg to floor_2, water-repellent and slick.
  - {name: slide, kind: slide, start: [5.5, 24, 2], heading_deg: 90, slope_deg: -20,
     length: 2.9238044, width: 3, thickness: 0.1, contact_angle_deg: 115, friction: 0.01}

  # Borders around the level.
  - {name: border_left, kind: border, min: [-0.5, -0.5, -0.5], max: [0, 48.5, 4]}
  - {name: border_right, kind: border, min: [20, -0.5, -0.5], max: [20.5, 48.5, 4]}
  - {name: border_back, kind: border, min: [0, -0.5, -0.5], max: [20, 0, 4]}
  - {name: border_front, kind: border, min: [0, 48, -0.5], max: [20, 48.5, 0.8]}

static_droplets:
  - {name: drop_a, on: floor_4, at: [16.0, 4.0], radius: 0.35}
  - {name: drop_b, on: floor_2, at: [10.0, 31.0], radius: 0.4}
  - {name: drop_c, on: floor_3, at: [3.0, 18.0], radius: 0.3}
  # The cluster of twenty for the merging experiment (chapter 6.3), c01 .. c20.
  - {grid: {prefix: c, on: floor_4, origin: [1.5, 1.5], spacing: [1.4, 1.4], cols: 5, rows: 4,
            radius: 0.25}}
