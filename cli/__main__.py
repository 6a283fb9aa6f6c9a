from skypoint.cli.main import main

main()
