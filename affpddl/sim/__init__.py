"""Physics simulation of a scene (PyBullet), pictures of it, and pictures of behaviour trees.

    world.py     SimWorld: the scene's robot, obstacles and bodies in a PyBullet world of its own
    render.py    render / render_png: the scene's picture with TinyRenderer (no GPU, no display)
    camera.py    Camera and the framings: the scene, the task, a set of bounding boxes
    annotations.py  3D overlays, labels placed clear of each other, captions drawn over a picture
    gif.py       GifRecorder: animated GIFs of a run, rendered off the physics loop
    tree_svg.py  tree_svg / tree_png: the usual drawing of an affpddl.bt.model tree

Needs pybullet and Pillow (and trimesh/coacd for mesh shapes).  `import affpddl.sim` loads nothing heavy;
import the submodules.
"""
