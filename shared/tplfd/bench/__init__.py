"""The benchmarks behind ``tplfd bench AREA`` (learn, vision, motion, bus, sim, soak): each module's
``main(quick)`` prints figures. Timings live here, never in the tests; nothing in the library imports
this package."""
