"""The robot side of the service: a real RGB-D frame to an observation with Open3D
(``camera``), proposals drawn with matplotlib (``figures``), the ``observe`` / ``propose``
commands and ``bench cloud``.  It talks to a server only through ``client``."""
