# Sourced by the ns-3 comparison scripts (ns3_wifi.sh, compare_ns3.sh,
# compare_ns3_random.sh): installs libns3-dev if absent and builds the peer program
# ns3_wifi.cc into BIN when BIN is missing or older than the source.
#   build_ns3_peer BIN
build_ns3_peer() {
    local bin=$1 src
    src=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/ns3_wifi.cc
    dpkg -s libns3-dev >/dev/null 2>&1 || apt-get install -y -q libns3-dev >/dev/null
    if [[ ! -x $bin || $src -nt $bin ]]; then
        g++ -O2 -std=c++17 "$src" -o "$bin" \
            -lns3-wifi -lns3-propagation -lns3-mobility -lns3-network -lns3-core
    fi
}
