# Scripts for people live here (setup-deps.sh, test.sh, demo.sh, plot_session.py).
