// Peer baseline for dmpcsim's shared wireless channel: ns-3 3.37 802.11a broadcast
// DCF on a workload file that dmpcsim reads too.  Not part of the main build.
//
// Workload file format (plain text, one directive per line; '#' starts a comment that
// runs to the end of the line; blank lines ignored; fields separated by blanks):
//
//   duration_s <T>                    simulated seconds; sends happen at t < T
//   mpdu_bytes <B>                    bytes of each frame on the air: MAC header (24)
//                                     + LLC/SNAP (8) + payload + FCS (4); 48 <= B <=
//                                     2304 (the payload carries the sender id and a
//                                     sequence number, 12 bytes)
//   node <id> <x_m> <y_m> <offset_s> <period_s>
//                                     one line per node, ids 0..n-1 in order; the node
//                                     sends one broadcast frame at offset_s,
//                                     offset_s + period_s, ... while t < T;
//                                     period_s 0 = never sends
//
// duration_s and mpdu_bytes must come before the first node line.  Times are written
// with enough digits to be exact to the nanosecond (ns-3's time resolution).
//
// Configuration (fixed, matching what dmpcsim's channel model reproduces): 802.11a,
// 6 Mb/s OFDM for data and non-unicast (ConstantRateWifiManager), AdhocWifiMac without
// QoS (one DCF Txop, AIFSN 2 so AIFS = DIFS), YansWifiChannel with constant-speed delay
// and LogDistance loss (exponent 3, 1 m, 46.6777 dB), 16.0206 dBm (40 mW) tx power,
// static nodes.  Everything else is the 3.37 default; the program prints the values it
// actually ran with so docs/CHANNEL_NS3.md can quote them.
//
// usage: ns3_wifi <workload> [--pairs=FILE.csv] [--reach-dbm=X] [--seed=N] [--quiet]
//   --reach-dbm: a receiver is "in reach" of a sender when the loss model's rx power is
//   >= X dBm (default: the preamble detection model's MinimumRssi, -82 dBm), i.e. a
//   frame alone on the medium would be received.
//
// The 36-byte overhead is checked on every run: PhyTxBegin's packet (MAC header + LLC/SNAP
// + payload + FCS) must be mpdu_bytes long (phy_tx_size, phy_tx_size_mismatch=0).
//
// Output: one "RESULT" line with the totals (frames sent, MAC queue drops, receptions
// expected over in-reach pairs, delivered, decode errors, access delay from Send to
// PhyTxBegin, events, CPU), then one "DROP" line per PHY drop reason
// seen (WifiPhyRxfailureReason names, counted only for in-reach (sender, receiver)
// pairs, plus the total over all pairs).  --pairs writes
//   sender,receiver,distance_m,rx_dbm,in_reach,sent,delivered,rx_error,<reason...>
// per ordered pair that saw a frame or is in reach.
#include "ns3/core-module.h"
#include "ns3/mobility-module.h"
#include "ns3/network-module.h"
#include "ns3/propagation-module.h"
#include "ns3/wifi-module.h"
#include "ns3/interference-helper.h"

#include <time.h>
#include <cmath>
#include <algorithm>
#include <cstring>
#include <climits>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace ns3;

static double cpu_now()
{
    timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

struct NodeSpec
{
    double x, y, offset, period;
};

// Per ordered (sender, receiver) pair.
struct Pair
{
    uint64_t delivered = 0, rxError = 0;
    std::map<std::string, uint64_t> drops;
};

static const uint16_t kProto = 0x88B5; // local experimental ethertype
static const uint32_t kOverhead = 24 + 8 + 4; // non-QoS data header + LLC/SNAP + FCS
static double g_T;
static uint32_t g_mpdu, g_n;
static std::vector<NodeSpec> g_nodes;
static std::vector<Ptr<WifiNetDevice>> g_dev;
static std::map<Mac48Address, uint32_t> g_macToNode;
static std::vector<uint64_t> g_sent;           // per sender: frames handed to the MAC
static std::vector<std::vector<int64_t>> g_enqNs; // per sender, per seq: when handed to the MAC
// Access delay = PhyTxBegin - hand-over to the MAC.  Exactly DIFS (34 us) means the DCF
// sent without backoff; the histogram in whole slots beyond DIFS shows the backoff law.
static int64_t g_delayMin = INT64_MAX, g_delayMax = 0, g_delaySum = 0, g_delayN = 0, g_delayDifs = 0;
static std::vector<std::vector<Pair>> g_pair;  // [sender][receiver]
static uint64_t g_macDrop = 0, g_macExpired = 0, g_txBegin = 0, g_txSizeBad = 0;
static uint32_t g_txSizeSeen = 0;

static void Send(uint32_t i)
{
    uint8_t buf[2048] = {0};
    uint64_t seq = g_sent[i]++;
    g_enqNs[i].push_back(Simulator::Now().GetNanoSeconds());
    std::memcpy(buf, &i, 4); // sender id travels in the payload: no MAC address lookup
    std::memcpy(buf + 4, &seq, 8);
    Ptr<Packet> p = Create<Packet>(buf, g_mpdu - kOverhead);
    g_dev[i]->Send(p, g_dev[i]->GetBroadcast(), kProto);
    Time next = Simulator::Now() + Seconds(g_nodes[i].period);
    if (next < Seconds(g_T))
        Simulator::Schedule(Seconds(g_nodes[i].period), &Send, i);
}

static void Rx(Ptr<NetDevice> dev, Ptr<const Packet> p, uint16_t, const Address&, const Address&,
               NetDevice::PacketType)
{
    uint32_t s;
    p->CopyData(reinterpret_cast<uint8_t*>(&s), 4);
    g_pair[s][dev->GetNode()->GetId()].delivered++;
}

// The PHY traces carry the whole MPDU; its Addr2 names the sender.
static int SenderOf(Ptr<const Packet> p)
{
    WifiMacHeader h;
    if (p->PeekHeader(h) == 0 || !h.IsData())
        return -1;
    auto it = g_macToNode.find(h.GetAddr2());
    return it == g_macToNode.end() ? -1 : (int)it->second;
}

static void PhyDrop(uint32_t r, Ptr<const Packet> p, WifiPhyRxfailureReason why)
{
    int s = SenderOf(p);
    if (s < 0)
        return;
    std::ostringstream os;
    os << why;
    g_pair[s][r].drops[os.str()]++;
}

static void RxError(uint32_t r, Ptr<const Packet> p, double)
{
    int s = SenderOf(p);
    if (s >= 0)
        g_pair[s][r].rxError++;
}

static int64_t g_difsNs;

static void TxBegin(uint32_t node, Ptr<const Packet> p, double)
{
    g_txBegin++;
    Ptr<Packet> c = p->Copy();
    WifiMacHeader h;
    LlcSnapHeader llc;
    c->RemoveHeader(h);
    c->RemoveHeader(llc);
    uint8_t b[12];
    uint64_t seq;
    if (c->CopyData(b, 12) == 12 && (std::memcpy(&seq, b + 4, 8), seq < g_enqNs[node].size()))
    {
        int64_t d = Simulator::Now().GetNanoSeconds() - g_enqNs[node][seq];
        g_delayMin = std::min(g_delayMin, d);
        g_delayMax = std::max(g_delayMax, d);
        g_delaySum += d;
        g_delayN++;
        g_delayDifs += d == g_difsNs;
    }
    g_txSizeSeen = p->GetSize();
    if (p->GetSize() != g_mpdu)
        g_txSizeBad++;
}

static void QueueDrop(Ptr<const WifiMpdu>) { g_macDrop++; }
static void QueueExpired(Ptr<const WifiMpdu>) { g_macExpired++; }

// Every readable attribute of an object (and its parents), as the object holds it now.
static void PrintAttributes(const char* label, Ptr<Object> o)
{
    std::printf("CONFIG %s type=%s", label, o->GetInstanceTypeId().GetName().c_str());
    for (TypeId t = o->GetInstanceTypeId(); t != Object::GetTypeId(); t = t.GetParent())
        for (uint32_t i = 0; i < t.GetAttributeN(); ++i)
        {
            TypeId::AttributeInformation a = t.GetAttribute(i);
            std::string s;
            Ptr<AttributeValue> v = a.checker->Create();
            if (!(a.flags & TypeId::ATTR_GET) || !a.accessor->HasGetter())
            {
                // write-only (e.g. RxNoiseFigure): the default, marked as such
                v = a.initialValue->Copy();
                s = "default:";
            }
            else if (!a.accessor->Get(PeekPointer(o), *v))
                continue;
            s += v->SerializeToString(a.checker);
            if (auto pv = DynamicCast<PointerValue>(v))
                s = pv->GetObject() ? pv->GetObject()->GetInstanceTypeId().GetName() : "null";
            if (s.size() > 60)
                continue; // channel tables and the like
            std::printf(" %s=%s", a.name.c_str(), s.c_str());
        }
    std::printf("\n");
}

// What the helper will install: its factories are protected, so look through a subclass.
struct PhyHelperPeek : public YansWifiPhyHelper
{
    void Print() const
    {
        std::ostringstream os;
        os << "CONFIG helper error_rate_model="
           << (m_errorRateModel[0].IsTypeIdSet() ? m_errorRateModel[0].GetTypeId().GetName() : "none")
           << " preamble_detection_model="
           << (m_preambleDetectionModel[0].IsTypeIdSet() ? m_preambleDetectionModel[0].GetTypeId().GetName()
                                                         : "none")
           << " frame_capture_model="
           << (m_frameCaptureModel[0].IsTypeIdSet() ? m_frameCaptureModel[0].GetTypeId().GetName() : "none")
           << " interference_helper=" << m_interferenceHelper.GetTypeId().GetName();
        std::printf("%s\n", os.str().c_str());
    }
};

// The PHY's InterferenceHelper (which owns the error rate model) is protected too.
struct PhyPeek : public YansWifiPhy
{
    static Ptr<InterferenceHelper> Interference(Ptr<WifiPhy> p)
    {
        return static_cast<PhyPeek*>(PeekPointer(p))->m_interference;
    }
};

static bool ReadWorkload(const char* path)
{
    std::ifstream in(path);
    if (!in)
        return false;
    std::string line;
    g_T = -1;
    g_mpdu = 0;
    while (std::getline(in, line))
    {
        line = line.substr(0, line.find('#'));
        std::istringstream ls(line);
        std::string key;
        if (!(ls >> key))
            continue;
        if (key == "duration_s")
            ls >> g_T;
        else if (key == "mpdu_bytes")
            ls >> g_mpdu;
        else if (key == "node")
        {
            uint32_t id;
            NodeSpec s;
            if (!(ls >> id >> s.x >> s.y >> s.offset >> s.period) || id != g_nodes.size())
            {
                std::fprintf(stderr, "bad node line: %s\n", line.c_str());
                return false;
            }
            g_nodes.push_back(s);
        }
        else
        {
            std::fprintf(stderr, "unknown directive: %s\n", key.c_str());
            return false;
        }
    }
    if (g_T <= 0 || g_mpdu < kOverhead + 12 || g_mpdu > 2304 || g_nodes.empty())
    {
        std::fprintf(stderr, "need duration_s > 0, 48 <= mpdu_bytes <= 2304, nodes\n");
        return false;
    }
    return true;
}

int main(int argc, char** argv)
{
    if (argc < 2)
    {
        std::fprintf(stderr, "usage: %s workload [--pairs=F] [--reach-dbm=X] [--seed=N] [--quiet]\n",
                     argv[0]);
        return 2;
    }
    std::string pairsPath;
    double reachDbm = NAN;
    uint32_t seed = 1;
    bool quiet = false;
    for (int a = 2; a < argc; ++a)
    {
        std::string s = argv[a];
        if (s.rfind("--pairs=", 0) == 0)
            pairsPath = s.substr(8);
        else if (s.rfind("--reach-dbm=", 0) == 0)
            reachDbm = std::stod(s.substr(12));
        else if (s.rfind("--seed=", 0) == 0)
            seed = std::stoul(s.substr(7));
        else if (s == "--quiet")
            quiet = true;
        else
        {
            std::fprintf(stderr, "unknown option %s\n", s.c_str());
            return 2;
        }
    }
    if (!ReadWorkload(argv[1]))
        return 2;
    g_n = g_nodes.size();
    double c0 = cpu_now();
    RngSeedManager::SetSeed(12345);
    RngSeedManager::SetRun(seed); // backoff draws are ns-3's own; the run number varies them

    NodeContainer nodes;
    nodes.Create(g_n);
    for (uint32_t i = 0; i < g_n; ++i)
    {
        Ptr<ConstantPositionMobilityModel> m = CreateObject<ConstantPositionMobilityModel>();
        m->SetPosition(Vector(g_nodes[i].x, g_nodes[i].y, 0));
        nodes.Get(i)->AggregateObject(m);
    }

    WifiHelper wifi;
    wifi.SetStandard(WIFI_STANDARD_80211a);
    wifi.SetRemoteStationManager("ns3::ConstantRateWifiManager", "DataMode",
                                 StringValue("OfdmRate6Mbps"), "ControlMode",
                                 StringValue("OfdmRate6Mbps"), "NonUnicastMode",
                                 StringValue("OfdmRate6Mbps"));
    Ptr<YansWifiChannel> channel = CreateObject<YansWifiChannel>();
    Ptr<LogDistancePropagationLossModel> loss = CreateObject<LogDistancePropagationLossModel>();
    loss->SetAttribute("Exponent", DoubleValue(3.0));
    loss->SetAttribute("ReferenceDistance", DoubleValue(1.0));
    loss->SetAttribute("ReferenceLoss", DoubleValue(46.6777));
    channel->SetPropagationLossModel(loss);
    channel->SetPropagationDelayModel(CreateObject<ConstantSpeedPropagationDelayModel>());
    PhyHelperPeek phy;
    phy.SetChannel(channel);
    phy.Set("TxPowerStart", DoubleValue(16.0206));
    phy.Set("TxPowerEnd", DoubleValue(16.0206));
    WifiMacHelper mac;
    mac.SetType("ns3::AdhocWifiMac", "QosSupported", BooleanValue(false));
    NetDeviceContainer devs = wifi.Install(phy, mac, nodes);

    g_dev.resize(g_n);
    g_sent.assign(g_n, 0);
    g_enqNs.assign(g_n, {});
    g_pair.assign(g_n, std::vector<Pair>(g_n));
    for (uint32_t i = 0; i < g_n; ++i)
    {
        g_dev[i] = DynamicCast<WifiNetDevice>(devs.Get(i));
        g_macToNode[Mac48Address::ConvertFrom(g_dev[i]->GetAddress())] = i;
        nodes.Get(i)->RegisterProtocolHandler(MakeCallback(&Rx), kProto, g_dev[i]);
        Ptr<WifiPhy> p = g_dev[i]->GetPhy();
        p->TraceConnectWithoutContext("PhyRxDrop", MakeBoundCallback(&PhyDrop, i));
        p->TraceConnectWithoutContext("PhyTxBegin", MakeBoundCallback(&TxBegin, i));
        p->GetState()->TraceConnectWithoutContext("RxError", MakeBoundCallback(&RxError, i));
        Ptr<WifiMacQueue> q = g_dev[i]->GetMac()->GetTxop()->GetWifiMacQueue();
        q->TraceConnectWithoutContext("DropBeforeEnqueue", MakeCallback(&QueueDrop));
        q->TraceConnectWithoutContext("Expired", MakeCallback(&QueueExpired));
    }

    // Reach from the same loss model the channel uses (and the preamble detection
    // model's RSSI floor unless overridden): expected receptions are counted over it.
    if (std::isnan(reachDbm))
    {
        DoubleValue v;
        CreateObject<ThresholdPreambleDetectionModel>()->GetAttribute("MinimumRssi", v);
        reachDbm = v.Get();
    }
    double txDbm = g_dev[0]->GetPhy()->GetTxPowerStart();
    std::vector<std::vector<double>> rxDbm(g_n, std::vector<double>(g_n));
    for (uint32_t s = 0; s < g_n; ++s)
        for (uint32_t r = 0; r < g_n; ++r)
            rxDbm[s][r] = loss->CalcRxPower(txDbm, nodes.Get(s)->GetObject<MobilityModel>(),
                                            nodes.Get(r)->GetObject<MobilityModel>());

    if (!quiet)
    {
        Ptr<WifiPhy> p0 = g_dev[0]->GetPhy();
        phy.Print();
        PrintAttributes("phy", p0);
        Ptr<InterferenceHelper> ih = PhyPeek::Interference(p0);
        PrintAttributes("interference", ih);
        PrintAttributes("error_rate_model", ih->GetErrorRateModel());
        PrintAttributes("preamble_detection_default", CreateObject<ThresholdPreambleDetectionModel>());
        PrintAttributes("mac", g_dev[0]->GetMac());
        PrintAttributes("txop", g_dev[0]->GetMac()->GetTxop());
        PrintAttributes("queue", g_dev[0]->GetMac()->GetTxop()->GetWifiMacQueue());
        PrintAttributes("station_manager", g_dev[0]->GetRemoteStationManager());
        PrintAttributes("loss", loss);
        // ChannelAccessManager::GetEifsNoDifs is private; it is set from these two
        // (channel-access-manager.cc, SetupPhyListener) -- see docs/CHANNEL_NS3.md.
        Time eifsNoDifs = p0->GetSifs() + p0->GetAckTxTime();
        Ptr<Txop> txop = g_dev[0]->GetMac()->GetTxop();
        std::printf("CONFIG timing slot_us=%.0f sifs_us=%.0f difs_us=%.0f eifs_no_difs_us=%.0f "
                    "eifs_us=%.0f ack_tx_us=%.0f cwmin=%u cwmax=%u aifsn=%u qos=%d "
                    "noise_floor_dbm=%.3f queue_max_delay_ms=%.0f\n",
                    p0->GetSlot().GetMicroSeconds() * 1.0, p0->GetSifs().GetMicroSeconds() * 1.0,
                    (p0->GetSifs() + txop->GetAifsn() * p0->GetSlot()).GetMicroSeconds() * 1.0,
                    eifsNoDifs.GetMicroSeconds() * 1.0,
                    (eifsNoDifs + p0->GetSifs() + txop->GetAifsn() * p0->GetSlot())
                            .GetMicroSeconds() *
                        1.0,
                    p0->GetAckTxTime().GetMicroSeconds() * 1.0, txop->GetMinCw(), txop->GetMaxCw(),
                    txop->GetAifsn(), g_dev[0]->GetMac()->GetQosSupported(),
                    // thermal noise over the 20 MHz channel times the noise figure, the
                    // same expression InterferenceHelper uses
                    10 * std::log10(1.3803e-23 * 290.0 * 20e6 * std::pow(10.0, 7.0 / 10.0)) + 30,
                    txop->GetWifiMacQueue()->GetMaxDelay().GetMilliSeconds() * 1.0);
        WifiTxVector tv;
        tv.SetMode(WifiMode("OfdmRate6Mbps"));
        tv.SetPreambleType(WIFI_PREAMBLE_LONG);
        tv.SetChannelWidth(20);
        // The error model as the PHY holds it, plus the two classic ones for comparison:
        // frame success for one chunk of the whole MPDU at a constant SINR.
        Ptr<ErrorRateModel> erm = ih->GetErrorRateModel();
        Ptr<ErrorRateModel> yans = CreateObject<YansErrorRateModel>();
        Ptr<ErrorRateModel> nist = CreateObject<NistErrorRateModel>();
        WifiTxVector ev;
        ev.SetMode(WifiMode("OfdmRate6Mbps"));
        ev.SetPreambleType(WIFI_PREAMBLE_LONG);
        ev.SetChannelWidth(20);
        for (double db = -4.0; db <= 6.01; db += 0.5)
        {
            double snr = std::pow(10.0, db / 10.0);
            std::printf("CONFIG per_6mbps mpdu_bytes=%u sinr_db=%.1f installed=%.6f yans=%.6f "
                        "nist=%.6f\n",
                        g_mpdu, db, 1 - erm->GetChunkSuccessRate(ev.GetMode(), ev, snr, 8 * g_mpdu),
                        1 - yans->GetChunkSuccessRate(ev.GetMode(), ev, snr, 8 * g_mpdu),
                        1 - nist->GetChunkSuccessRate(ev.GetMode(), ev, snr, 8 * g_mpdu));
        }
        std::printf("CONFIG airtime mpdu_bytes=%u payload_bytes=%u preamble_detection_us=%.0f "
                    "preamble_and_header_us=%.0f duration_us=%.0f\n",
                    g_mpdu, g_mpdu - kOverhead,
                    WifiPhy::GetPreambleDetectionDuration().GetMicroSeconds() * 1.0,
                    WifiPhy::CalculatePhyPreambleAndHeaderDuration(tv).GetMicroSeconds() * 1.0,
                    WifiPhy::CalculateTxDuration(g_mpdu, tv, WIFI_PHY_BAND_5GHZ).GetMicroSeconds() *
                        1.0);
    }

    {
        Ptr<WifiPhy> p0 = g_dev[0]->GetPhy();
        g_difsNs = (p0->GetSifs() + g_dev[0]->GetMac()->GetTxop()->GetAifsn() * p0->GetSlot())
                       .GetNanoSeconds();
    }
    for (uint32_t i = 0; i < g_n; ++i)
        if (g_nodes[i].period > 0 && g_nodes[i].offset < g_T)
            Simulator::ScheduleWithContext(i, Seconds(g_nodes[i].offset), &Send, i);
    // Run past the last send so the last frames can finish (MaxDelay bounds the queue).
    Simulator::Stop(Seconds(g_T + 1.0));
    double c1 = cpu_now();
    Simulator::Run();
    double c2 = cpu_now();
    uint64_t events = Simulator::GetEventCount();

    uint64_t sent = 0, expected = 0, delivered = 0, deliveredInReach = 0, rxErr = 0, queued = 0;
    std::map<std::string, uint64_t> dropsReach, dropsAll;
    for (uint32_t s = 0; s < g_n; ++s)
    {
        sent += g_sent[s];
        queued += g_dev[s]->GetMac()->GetTxop()->GetWifiMacQueue()->GetNPackets();
        for (uint32_t r = 0; r < g_n; ++r)
        {
            Pair& pr = g_pair[s][r];
            bool reach = s != r && rxDbm[s][r] >= reachDbm;
            if (reach)
                expected += g_sent[s];
            delivered += pr.delivered;
            if (reach)
                deliveredInReach += pr.delivered, rxErr += pr.rxError;
            for (auto& d : pr.drops)
            {
                dropsAll[d.first] += d.second;
                if (reach)
                    dropsReach[d.first] += d.second;
            }
        }
    }
    // In-reach frames with no delivery, decode error or drop trace: still queued or in
    // flight at the end, or never sent because the MAC dropped them.
    long long unaccounted = (long long)expected - (long long)(deliveredInReach + rxErr);
    for (auto& d : dropsReach)
        unaccounted -= d.second;
    std::printf("RESULT file=%s n=%u duration_s=%g mpdu_bytes=%u reach_dbm=%g sent=%llu "
                "on_air=%llu mac_drop_full=%llu mac_drop_expired=%llu queued_at_end=%llu "
                "expected=%llu delivered=%llu delivered_in_reach=%llu delivery_ratio=%.6f "
                "rx_error_in_reach=%llu unaccounted_in_reach=%lld phy_tx_size=%u phy_tx_size_mismatch=%llu events=%llu "
                "access_delay_us_min=%.3f access_delay_us_mean=%.3f access_delay_us_max=%.3f "
                "access_at_difs=%llu setup_cpu_s=%.3f run_cpu_s=%.3f cpu_per_frame_us=%.2f\n",
                argv[1], g_n, g_T, g_mpdu, reachDbm, (unsigned long long)sent,
                (unsigned long long)g_txBegin, (unsigned long long)g_macDrop,
                (unsigned long long)g_macExpired, (unsigned long long)queued,
                (unsigned long long)expected, (unsigned long long)delivered,
                (unsigned long long)deliveredInReach,
                expected ? (double)deliveredInReach / expected : 0.0, (unsigned long long)rxErr,
                (long long)unaccounted, g_txSizeSeen, (unsigned long long)g_txSizeBad, (unsigned long long)events,
                g_delayN ? g_delayMin / 1e3 : 0.0, g_delayN ? g_delaySum / 1e3 / g_delayN : 0.0,
                g_delayMax / 1e3, (unsigned long long)g_delayDifs, c1 - c0,
                c2 - c1, sent ? 1e6 * (c2 - c1) / sent : 0.0);
    for (auto& d : dropsAll)
        std::printf("DROP reason=%s in_reach=%llu all=%llu\n", d.first.c_str(),
                    (unsigned long long)dropsReach[d.first], (unsigned long long)d.second);

    if (!pairsPath.empty())
    {
        std::vector<std::string> reasons;
        for (auto& d : dropsAll)
            reasons.push_back(d.first);
        std::ofstream out(pairsPath);
        out << "sender,receiver,distance_m,rx_dbm,in_reach,sent,delivered,rx_error";
        for (auto& r : reasons)
            out << "," << r;
        out << "\n";
        for (uint32_t s = 0; s < g_n; ++s)
            for (uint32_t r = 0; r < g_n; ++r)
            {
                Pair& pr = g_pair[s][r];
                bool reach = s != r && rxDbm[s][r] >= reachDbm;
                if (s == r || (!reach && pr.delivered == 0 && pr.rxError == 0 && pr.drops.empty()))
                    continue;
                char head[128];
                std::snprintf(head, sizeof head, "%u,%u,%.3f,%.3f,%d,%llu,%llu,%llu", s, r,
                              std::hypot(g_nodes[s].x - g_nodes[r].x, g_nodes[s].y - g_nodes[r].y),
                              rxDbm[s][r], reach, (unsigned long long)g_sent[s],
                              (unsigned long long)pr.delivered, (unsigned long long)pr.rxError);
                out << head;
                for (auto& rr : reasons)
                    out << "," << (pr.drops.count(rr) ? pr.drops[rr] : 0);
                out << "\n";
            }
    }
    Simulator::Destroy();
    return 0;
}
