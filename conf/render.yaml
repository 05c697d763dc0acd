# Videos of roll-outs (python -m bench.render), the live replay (python -m bench.view) and the
# report's videos (make report). Read by bench/render/config.py; every key can be overridden on
# the command line (render.size=[480,270], render.camera=front, ...). See docs/rendering.md.

meshes:                      # the iCub's visual meshes (bench/robot/visual.py): rendering only
  group: 2                   # geom group of the mesh geoms (physics geoms are group 0); no contact, no inertia
  cache: ~/.cache/bench/meshes   # converted OBJ files (not committed); $BENCH_MESH_CACHE wins
  rgba: null                 # null: the meshes' own material colours; [r, g, b, a] for one colour
  alpha: 1.0                 # opacity of the meshes
  max_faces: null            # triangles per converted part at most (quadric decimation); null: all 51,569 of
                             # iCubNancy01's. 300 makes a frame ~5x cheaper in llvmpipe but opens holes in the torso

render:
  backend: egl               # MUJOCO_GL for offscreen rendering: egl (Mesa llvmpipe works), osmesa (libosmesa6)
  size: [320, 240]           # px (width, height) of one panel; even numbers (H.264 with 4:2:0 chroma)
  fps: 25                    # frames per second of simulated time; each frame shows the nearest control instant
  speed: 1.0                 # simulated seconds per second of video (0.5: slow motion)
  hold_end_s: 0.6            # s the last frame stays on screen
  camera: side               # a preset of `cameras`, or a mapping {lookat, distance, azimuth, elevation}
  cameras:                   # free cameras: lookat (m, world), distance (m), azimuth and elevation (deg)
    side: {lookat: [0.1, 0.0, 0.48], distance: 1.55, azimuth: 90.0, elevation: -6.0}        # from the robot's right: the back's bend in profile
    three_quarter: {lookat: [0.1, 0.0, 0.5], distance: 1.9, azimuth: 125.0, elevation: -12.0}
    front: {lookat: [0.1, 0.0, 0.5], distance: 1.9, azimuth: 180.0, elevation: -8.0}
  fovy: 45.0                 # deg, vertical field of view
  shadows: false             # Mesa llvmpipe renders a frame several times slower with shadows (docs/performance.md)
  reflection: false
  skybox: false
  background: [1.0, 1.0, 1.0]        # RGB 0-1 behind the scene (skybox off)
  floor: {rgba: [0.78, 0.78, 0.76, 1.0], emission: 0.5}   # drawn in place of the model's floor: lit at a grazing
                                                            # angle by the headlight, the plane alone is dark grey
  headlight: {ambient: [0.45, 0.45, 0.45], diffuse: [0.65, 0.65, 0.65], specular: [0.1, 0.1, 0.1]}
  box:                       # the 1 kg box, drawn between the two payload points (the forearms' distal ends)
    depth: 0.14              # m, along the robot's forward axis
    height: 0.12             # m
    inset: 0.035             # m, from each payload point to the box's side (the forearm's half-width)
    rgba: [0.80, 0.55, 0.25, 0.9]
    ghost_alpha: 0.25        # before the grasp: the box where it will be grasped, this opaque
  grasp_region:              # Eqs. 15-16 (x > x_min, z < z_max): its two boundaries as thin translucent sheets,
    depth: 0.45              # m, drawn from x_min forward       (x = x_min up to z_max, z = z_max from x_min);
    half_width: 0.3          # m, each side of the sagittal plane  x_min, z_max and return_z from the run
    thickness: 0.004         # m
    rgba: [0.15, 0.45, 0.85, 0.35]
  return_height:             # Eq. 17's return height (z = return_z) as a thin translucent sheet
    rgba: [0.85, 0.25, 0.25, 0.3]
  overlay:                   # text in a white strip above each panel (PIL's bundled font)
    strip_px: 36             # px, even (the frame's height is size[1] + this); two lines at font_size 13
    font_size: 13            # px
    margin: 3                # px from the strip's corner
    line_spacing: 2          # px between lines
    color: [20, 20, 20]      # RGB 0-255
    fell_color: [190, 30, 30]
  phase:                     # what the label says (bench/render/timeline.py)
    grasp_min_s: 0.3         # s the "grasp" label stays at least, when the palms rise right after the grasp
  video:                     # ffmpeg through imageio-ffmpeg (its bundled binary)
    codec: libx264
    crf: 30                  # H.264 quality (lower: better, larger); 30 keeps a clip at a few hundred kB
    preset: slow
    pix_fmt: yuv420p         # what browsers play
  poster: true               # also write a PNG of the frame at the best point's grasp (lift.png)

html:                        # make report: index.html, per-run pages and their videos (bench/table2/html.py)
  videos: true               # false: the pages without videos
  force: false               # true: render every video again (a kept video matches its run and these settings)
  n_jobs: 2                  # spawned rendering processes (joblib/loky)
  size: [320, 240]           # px of each video of the page (one panel: the start and each optimum apart)
  run_pages: all             # per-run pages: all (every run of the grid) or videos (the runs with a video)
  series_points: 120         # points per curve of the per-run pages' charts (evenly decimated, for size)
  chart: {width: 380, height: 190, margin: [46, 12, 22, 34]}   # px; margin left, right, top, bottom
