# The thesis's measurements (Simulation of Water Droplets using Metaballs on mobile phones,
# Utrecht 2012; /work/shared/thesis.md), transcribed for `droplet-rig bench thesis`.
# Every value cites its table or figure. Times in milliseconds unless the key says seconds.
# Phones: SGS2 Samsung Galaxy S2, NexusS Nexus S, Desire HTC Desire, SGS Samsung Galaxy S,
# DesireHD HTC Desire HD. Decimal commas of the thesis are written as points.
# Figures 4.1, 6.1, 7.1, 7.2, 8.1 and 8.2 are plots whose values the text does not print:
# Figure 4.1 plots Table 4.2 and Figure 6.1 plots Table 6.1 (the text says so); for 7.1, 7.2,
# 8.1 and 8.2 only what the text states is kept (under `stated`), marked as such.
phones: [SGS2, NexusS, Desire, SGS, DesireHD]

table_4_1:  # octree surface time per frame on route (a), ms; only the Galaxy S2 could run it
  cite: "Table 4.1"
  runs: {SGS2: [39.8, 38.6, 37.4, 38.9, 36.8, 39.0, 36.1, 39.0, 39.3, 35.2]}
  average: {SGS2: 38.01}
  stddev: {SGS2: 1.5401}

table_4_2:  # marching cubes surface time per frame on route (a), ms
  cite: "Table 4.2 (plotted as Figure 4.1)"
  runs:
    SGS2: [16.2, 15.4, 16.5, 16.3, 15.6, 17.5, 16.7, 16.5, 16.2, 15.6]
    NexusS: [48.7, 41.6, 38.9, 41.1, 42.0, 38.2, 45.0, 39.7, 43.4, 43.0]
    Desire: [29.6, 29.8, 28.7, 28.8, 29.3, 27.6, 28.1, 29.4, 29.1, 30.2]
    SGS: [38.5, 39.1, 40.6, 37.4, 39.6, 38.8, 37.6, 37.5, 38.1, 36.9]
    DesireHD: [32.0, 26.7, 27.4, 26.7, 26.3, 26.4, 25.9, 26.4, 25.9, 26.6]
  average: {SGS2: 16.25, NexusS: 42.16, Desire: 29.06, SGS: 38.41, DesireHD: 27.03}
  stddev: {SGS2: 0.6204, NexusS: 3.1074, Desire: 0.7862, SGS: 1.1415, DesireHD: 1.7987}

memory_4:  # chapter 4.1, text: Nexus S only
  cite: "Section 4.1 (text)"
  stated:
    marching_max_statics: 4   # "not possible to run the simulation with more than four static water droplets"
    octree_statics_ok: 10     # "showed no problem with even ten static water droplets"

table_5_1:  # following, movement time per step, ms
  cite: "Table 5.1"
  runs:
    SGS2: [0.0838, 0.0722, 0.0524, 0.0836, 0.0733, 0.0631, 0.0666, 0.0967, 0.0772, 0.0837]
    NexusS: [0.0598, 0.0766, 0.0677, 0.0716, 0.0579, 0.0564, 0.1174, 0.0741, 0.1012, 0.0990]
    Desire: [0.1225, 0.1155, 0.1325, 0.1507, 0.1190, 0.1626, 0.1282, 0.1367, 0.1696, 0.1651]
    SGS: [0.0714, 0.2622, 0.0718, 0.0909, 0.0694, 0.0745, 0.0716, 0.0848, 0.1007, 0.0905]
    DesireHD: [0.0944, 0.1330, 0.1012, 0.1084, 0.1052, 0.0902, 0.0830, 0.0853, 0.1021, 0.0960]
  average: {SGS2: 0.07526, NexusS: 0.07817, Desire: 0.14024, SGS: 0.09878, DesireHD: 0.09988}
  stddev: {SGS2: 0.012630668, NexusS: 0.020809562, Desire: 0.020233976, SGS: 0.058409394, DesireHD: 0.0143015}

table_5_2:  # interpolation, movement time per step, ms
  cite: "Table 5.2"
  runs:
    SGS2: [0.0098, 0.0233, 0.0104, 0.0107, 0.0111, 0.0251, 0.0155, 0.0196, 0.0118, 0.0212]
    NexusS: [0.01597, 0.01897, 0.02247, 0.02693, 0.03040, 0.02464, 0.02643, 0.02735, 0.01829, 0.02561]
    Desire: [0.0606, 0.0423, 0.0401, 0.0313, 0.0408, 0.0424, 0.0409, 0.0387, 0.0523, 0.0451]
    SGS: [0.0255, 0.0324, 0.0208, 0.0217, 0.0249, 0.0179, 0.0225, 0.0262, 0.0227, 0.0204]
    DesireHD: [0.0229, 0.0280, 0.0300, 0.0316, 0.0353, 0.0344, 0.0217, 0.0269, 0.0315, 0.0423]
  average: {SGS2: 0.01585, NexusS: 0.023706, Desire: 0.04345, SGS: 0.0235, DesireHD: 0.03046}
  stddev: {SGS2: 0.005922321, NexusS: 0.004637246, Desire: 0.007975832, SGS: 0.004022161, DesireHD: 0.006095025}

visual_5_1:  # section 5.1.1, text only (no numbers)
  cite: "Section 5.1.1 (text)"
  stated:
    ramp_following: "parts of the water droplet stay on the ground while the first part moves up the ramp"
    ramp_interpolation: "the whole water droplet moves upwards on the ramp (it seems to flick)"
    fall_following: "the droplet seems to stretch in the air, as if part of it falls slower"
    fall_interpolation: "the droplet changes back to the sphere-like form as soon as it starts falling"

table_6_1:  # time until the moving droplet moves normally again, SECONDS, by number of statics (octree)
  cite: "Table 6.1 (plotted as Figure 6.1)"
  unit: s
  # "<1" and "<2" of the thesis are kept as the bound with `below: true`
  counts: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
  seconds:
    SGS2: [1, 2, 2, 3, 3, 4, 5, 5, 6, 7, 7, 7, 7, 8, 9, 9, 10, 10, 11, 12]
    NexusS: [1, 2, 3, 4, 5, 5, 6, 7, 9, 9, 9, 11, 11, 12, 13, 13, 14, 15, 16, 17]
    Desire: [1, 3, 4, 4, 5, 5, 6, 7, 9, 10, 11, 12, 13, 13, 15, 16, 16, 17, 20, 21]
    SGS: [1, 2, 2, 3, 4, 4, 4, 5, 6, 7, 7, 7, 8, 9, 10, 11, 11, 12, 13, 14]
    DesireHD: [1, 2, 2, 4, 4, 5, 6, 7, 8, 8, 8, 9, 11, 12, 13, 14, 14, 16, 17, 17]
  below:  # cells printed as "<N"
    SGS2: {1: true, 2: true}
    SGS: {1: true}
    DesireHD: {1: true}
  stated:
    forty_statics_start: true  # "possible to start the simulation with 40 static water droplets"

table_6_2:  # sink-in time of one static droplet, ms
  cite: "Table 6.2"
  runs:
    SGS2: [11.05, 14.1, 13.45, 11.6, 14.65, 14.85, 13.05, 16.6, 14.4, 14.2]
    NexusS: [12.7, 12.55, 12.25, 13.4, 13.05, 12.75, 12.45, 13.55, 12.7, 12.7]
    Desire: [21.7, 26.15, 21.65, 18.45, 20.95, 19.75, 21.25, 19.75, 19.55, 19.8]
    SGS: [12.25, 12.65, 12.7, 13.3, 12.35, 12.55, 12.4, 12.7, 12.85, 12.7]
    DesireHD: [16.5, 14.65, 14.9, 15.2, 14.85, 15.05, 16.0, 15.05, 15.25, 15.1]
  average: {SGS2: 13.795, NexusS: 12.81, Desire: 20.9, SGS: 12.645, DesireHD: 15.255}
  stddev: {SGS2: 1.611, NexusS: 0.408, Desire: 2.123, SGS: 0.296, DesireHD: 0.564}

merging_6_3:
  cite: "Section 6.3.1 (text)"
  stated:
    merged: 20              # "able to let the moving water droplet merge with twenty static water droplets"
    outside_grid_messages: 0

figure_7_1:  # octree depth vs surface time, one static droplet; values only plotted
  cite: "Figure 7.1 (text of 7.1, 7.1.1; values not printed)"
  depths_tried: [2, 3]      # depth 4 "computationally expensive", crashed most devices
  stated:
    depth3_above_ms: 100    # "on most of the mobile phones ... with a maximum depth of three even higher than 100 milliseconds"

figure_7_2:  # cube size vs surface time, route (a); values only plotted
  cite: "Figure 7.2 (text of 7.2; values not printed)"
  cube_sizes: [0.075, 0.1, 0.125, 0.15, 0.175, 0.2]  # "range from 0.075 to 0.2"; the steps between are our assumption
  stated:
    trend: "the calculation time lessens the higher the cube size gets"

figure_8:  # frame time per cube size, following (8.1) and interpolation (8.2); values only plotted
  cite: "Figures 8.1, 8.2 (text of chapter 8; values not printed)"
  band_ms: 18               # "moved smoothly when the calculation time was lower than or equal to 18 milliseconds"
  stated:
    following_above_band_at_lowest_resolution: [NexusS, SGS]
    interpolation_all_within_band_at_low_resolution: true
