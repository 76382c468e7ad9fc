name: tall
description: A 1.95 m adult; every length scaled from the default 1.75 m figure.
height_m: 1.95
