"""The MJCF vehicle files, installed as package data of ``nh_mujoco`` (see ``models/README.md``).

This directory stays at the top of the repository; ``pyproject.toml`` maps it to the package
``nh_mujoco.models`` so that a wheel carries the files. Nothing here is meant to be imported: the
physics layer finds the files through ``nh_mujoco.physics.models.MODELS_DIR``.
"""
