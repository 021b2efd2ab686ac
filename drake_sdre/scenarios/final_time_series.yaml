# The regulation for several final times (docs/method.md §10).
series: regulation
description: "regulation for t_final in {2, 3, 4, 5, 6} s"
parameter: t_final
values: [2, 3, 4, 5, 6]
