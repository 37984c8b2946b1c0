"""Behaviour trees: the BT model (model.py), BT.CPP v4 XML (xml.py), a Python
ticker with BT.CPP's semantics (tick.py), and running a tree in BT.CPP itself
through behaviortreepy (btcpp.py, imported on its own: it needs the wheel)."""
