from bco.cli import main

main()
