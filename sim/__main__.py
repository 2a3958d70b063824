from sim.emulator_cli import main

raise SystemExit(main())
