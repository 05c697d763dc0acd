# Example initial set from outside the tree: your own recordings (Xsens MVNX), paths relative to
# the working directory (run from the repository root) or absolute. The ProMPs are fitted to
# every file listed, as Table I's sets are (conf/init/rall.yaml lists four).
name: mine
paths: [examples/my_demos/my_lift.mvnx]
