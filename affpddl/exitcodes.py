"""The exit codes of the `affpddl` command: frozen, since scripts rely on them.

| code | meaning |
| ---- | ------- |
| 0    | success: the check passed, the plan was found, the file was written |
| 1    | no plan exists, or the search was exhausted (the reason is printed) |
| 2    | bad usage or bad input: `FILE:LINE:COL: error: message` |
| 3    | a time or size limit was reached before an answer |
| 70   | internal error: a bug in affpddl (traceback with --debug) |
"""

OK = 0
NO_PLAN = 1
BAD_INPUT = 2
LIMIT = 3
INTERNAL = 70
