"""Physics simulation of a scene (PyBullet), pictures of it, and pictures of behaviour trees.

    world.py     SimWorld: the scene's robot, obstacles and bodies in a PyBullet world of its own
    render.py    render_png / GifRecorder: TinyRenderer images with 3D overlays (no GPU, no display)
    tree_svg.py  tree_svg / tree_png: the usual drawing of an affpddl.bt.model tree

Needs pybullet and Pillow (and trimesh/coacd for mesh shapes).  `import affpddl.sim` loads nothing heavy;
import the submodules.
"""
