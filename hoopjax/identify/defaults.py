"""The identification's defaults, without JAX (the command line's ``--help`` reads them)."""

#: s, the default segment length of multiple shooting.
DEFAULT_SEGMENT = 1.0
#: The default number of starts.
DEFAULT_STARTS = 3
#: Rows, the longest delay ``delay="auto"`` tries.
DEFAULT_MAX_DELAY = 5
#: What ``identify --params`` and ``excite --params`` take when not given: the parameters a
#: builder cannot weigh or measure.
DEFAULT_PARAMS = "I_h,I_a,beta_deg"
#: s, Hz, m and frequencies of an excitation design.
DEFAULT_EXCITE_T = 20.0
DEFAULT_EXCITE_RATE = 200.0
DEFAULT_TRAVEL_LIMIT = 1.0
DEFAULT_HARMONICS = 20
