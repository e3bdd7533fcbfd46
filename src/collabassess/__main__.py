from collabassess.cli.app import main

main()
