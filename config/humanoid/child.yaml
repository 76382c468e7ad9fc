name: child
description: A 1.2 m child; every length scaled from the default 1.75 m figure.
height_m: 1.2
