"""Videos of roll-outs: re-simulate a run's stored weights and film them with the iCub's meshes.

    python -m bench.render run_dir=DIR              # DIR/lift.mp4: the start and the best point side by side
    python -m bench.render run_dir=DIR which=best render.camera=front render.size=[480,270]

- `bench.render.config`: conf/render.yaml and its command-line overrides, validated.
- `bench.render.replay`: a run folder -> the problem rebuilt from its config, a point
  re-simulated with its full state at every control instant, its F checked against the stored one.
- `bench.render.timeline`: which control instant each video frame shows, and the phase there.
- `bench.render.frames`: offscreen frames (`mujoco.Renderer`), the box, the grasp region and
  the text overlay.
- `bench.render.video`: H.264 MP4 (imageio-ffmpeg), the poster PNG, and many videos at once in
  spawned processes (the report's).

Rendering needs an OpenGL backend chosen before MuJoCo is imported (``MUJOCO_GL``, see
`bench.render.config.use_backend`); no display is needed with ``egl``.
"""
