"""The identification's defaults, without JAX (the command line's ``--help`` reads them)."""

#: s, the default segment length of multiple shooting.
DEFAULT_SEGMENT = 1.0
#: The default number of starts.
DEFAULT_STARTS = 3
#: Rows, the longest delay ``delay="auto"`` tries.
DEFAULT_MAX_DELAY = 5
