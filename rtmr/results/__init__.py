"""Results: the one table of evaluated runs (``table``), the selections a report is over
(``select``), and the reports made from it (``report``: Tables 1 and 2, paired comparisons), with
their commands ``rtmr table`` and ``rtmr compare``."""
