"""`python -m affpddl` runs the command line."""

from affpddl.cli import main

main(prog_name="affpddl")
