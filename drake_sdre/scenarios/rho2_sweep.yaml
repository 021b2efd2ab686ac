# The regulation for each rho2_bar of the source's study (docs/method.md §10).
series: regulation
description: "regulation for rho2_bar in {0, 0.5, 1, 3, 7, 8.16, 10, 50}"
parameter: rho2_bar
values: [0, 0.5, 1, 3, 7, 8.16, 10, 50]
