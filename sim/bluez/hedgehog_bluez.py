'''A stand-in BlueZ for tests: python-dbusmock template, driven by the simulator.

Run on a private bus (see sim/bluez/README.md):

    python3 -m dbusmock --system -l LOG --template sim/bluez/hedgehog_bluez.py \
        -p '{"devices": [{"name": "DistoXBLE-0042", "model": "xble", "sim": "127.0.0.1:7777"}]}'

What it is
----------
It serves the part of BlueZ's D-Bus API that btleplug 0.13 (through
bluez-async 0.9) calls, as the BlueZ documents define it
(doc/org.bluez.Adapter.rst, org.bluez.Device.rst, org.bluez.GattService.rst,
org.bluez.GattCharacteristic.rst in the BlueZ source tree; earlier
adapter-api.txt, device-api.txt, gatt-api.txt):

- ``/`` is the ObjectManager: GetManagedObjects, InterfacesAdded,
  InterfacesRemoved.
- ``/org/bluez/hci0``, org.bluez.Adapter1: Address, AddressType, Name,
  Alias, Modalias, Powered, Discovering; StartDiscovery, StopDiscovery,
  SetDiscoveryFilter, GetDiscoveryFilters, RemoveDevice. A device appears
  (InterfacesAdded) only while discovery is on, as an advertisement would
  bring it.
- ``.../dev_XX_XX_XX_XX_XX_XX``, org.bluez.Device1: Address, AddressType,
  Name, Alias, Paired, Trusted, Blocked, Connected, ServicesResolved, RSSI,
  UUIDs, Adapter; Connect, Disconnect. Connect opens the simulator's TCP
  port (the radio link) and exports the GATT objects, then sets Connected
  and ServicesResolved.
- ``.../serviceXXXX``, org.bluez.GattService1: UUID, Primary, Device.
- ``.../serviceXXXX/charYYYY``, org.bluez.GattCharacteristic1: UUID,
  Service, Flags, Value, Notifying, MTU; StartNotify, StopNotify,
  WriteValue, ReadValue. Notifications are PropertiesChanged of Value.

The simulator drives it. Each device is one ``hedgehog sim --listen ADDR``
(or any listener speaking Hedgehog's GATT-over-TCP framing [HH],
sim/src/wire/gatt.rs): one length byte, then the message. StartNotify sends
the sim ``00 'S' uuid``; WriteValue of the family's command characteristic
sends the bytes as they are, of any other characteristic ``00 'W' uuid
value``. Every message the sim sends becomes a Value change on its
characteristic (a BRIC's first byte names it: 1 Primary, 2 Metadata, 3
Errors, and is not part of the value). A notification for a characteristic
nobody has StartNotify'd is dropped, as the device would not send it.

The GATT layouts below are the devices' own, copied from the device
documents (firmware-notes/: [XB] distox-ble.md, [S5] sap5.md, [CB]
sap6-discox.md, [BR] bric4-bric5.md), not read from Hedgehog's code, so a
wrong UUID on either side fails a test. BlueZ always hands out 128-bit
UUID strings, also for the BRIC's 16-bit ones, so they are written here in
that form.

Faults, for the tests, on the interface org.hedgehog.StandIn1 of ``/``:
Vanish(name) (out of range: the link drops, the device object is removed),
Return(name) (it advertises again: added at once while discovering, else
at the next StartDiscovery), RejectWrites(name, n) (the next n WriteValue
calls fail with org.bluez.Error.Failed), Stats() (a{sv}: counters).

What it is not: no pairing, no agent, no BR/EDR, no advertising data
beyond Name/UUIDs/RSSI, no descriptors (btleplug tolerates their absence),
no adapter power cycling. Why python-dbusmock and not zbus: it is the
maintained tool for mocking D-Bus system services (Debian packages it),
gives ObjectManager, Properties and the call log for free, and needs no
Rust build of its own.
'''

import socket
import sys
import zlib
from xml.etree import ElementTree

import dbus
import dbus.service
from gi.repository import GLib

from dbusmock import mockobject

BUS_NAME = 'org.bluez'
MAIN_OBJ = '/'
SYSTEM_BUS = True
IS_OBJECT_MANAGER = True

ADAPTER_IFACE = 'org.bluez.Adapter1'
DEVICE_IFACE = 'org.bluez.Device1'
SERVICE_IFACE = 'org.bluez.GattService1'
CHAR_IFACE = 'org.bluez.GattCharacteristic1'
CONTROL_IFACE = 'org.hedgehog.StandIn1'
ADAPTER_PATH = '/org/bluez/hci0'

NUS = '6e400001-b5a3-f393-e0a9-e50e24dcca9e'
NUS_2 = '6e400002-b5a3-f393-e0a9-e50e24dcca9e'
NUS_3 = '6e400003-b5a3-f393-e0a9-e50e24dcca9e'
SAP6 = '137c4435-8a64-4bcb-93f1-3792c6bdc96'


def bt16(short):
    '''A 16-bit Bluetooth SIG UUID in the 128-bit form BlueZ shows.'''
    return f'0000{short:04x}-0000-1000-8000-00805f9b34fb'


# model -> services: (service uuid, [(char uuid, flags, role)]).
# role: 'command' (host writes go to the sim as they are), a BRIC tag (the
# sim's messages starting with it are this characteristic's), 'notify' (the
# sim's messages are this characteristic's), None.
LAYOUTS = {
    # [XB]: write 6e400002 (host -> device), notify 6e400003.
    'xble': [(NUS, [(NUS_2, ['write', 'write-without-response'], 'command'),
                    (NUS_3, ['notify'], 'notify')])],
    # [S5] gatt_db.c: the roles the other way round; RX takes write and
    # write-without-response.
    'sap5': [(NUS, [(NUS_2, ['notify'], 'notify'),
                    (NUS_3, ['write', 'write-without-response'], 'command')])],
    # [CB] caveble.py: name (read), command (write), leg (read, notify).
    'sap6': [(SAP6 + '5', [(SAP6 + '6', ['read'], None),
                           (SAP6 + '7', ['write'], 'command'),
                           (SAP6 + '8', ['read', 'notify'], 'notify')])],
    # [BR]: Measurement Sync 0x58D0 (Primary, Metadata, Errors indicate;
    # Last Time read/write), Device Control 0x58E0 (0x58E1 read/write).
    'bric': [(bt16(0x58D0), [(bt16(0x58D1), ['indicate'], 1),
                             (bt16(0x58D2), ['indicate'], 2),
                             (bt16(0x58D3), ['indicate'], 3),
                             (bt16(0x58D4), ['read', 'write'], None)]),
             (bt16(0x58E0), [(bt16(0x58E1), ['read', 'write'], 'command')])],
}

# The stand-in's state, one entry per simulated device, by name.
DEVICES = {}
STATE = {'discovering': False, 'mock': None}


def log(msg):
    print(f'hedgehog-bluez: {msg}', file=sys.stderr, flush=True)


def failed(msg, name='org.bluez.Error.Failed'):
    return dbus.exceptions.DBusException(msg, name=name)


def device_address(name):
    '''A stable random-static address from the name (top bits 11).'''
    h = zlib.crc32(name.encode()).to_bytes(4, 'big') + bytes([len(name) & 0xFF, 0x5A])
    octets = [0xC0 | (h[0] & 0x3F)] + list(h[1:6])
    return ':'.join(f'{o:02X}' for o in octets)


class Device:
    '''One simulated device: its D-Bus objects and its link to the sim.'''

    def __init__(self, spec):
        self.name = spec['name']
        self.model = spec['model']
        if self.model not in LAYOUTS:
            raise ValueError(f'device {self.name}: unknown model {self.model!r} '
                             f'(one of {", ".join(LAYOUTS)})')
        host, _, port = spec['sim'].rpartition(':')
        self.sim = (host, int(port))
        self.address = spec.get('address') or device_address(self.name)
        self.path = ADAPTER_PATH + '/dev_' + self.address.replace(':', '_')
        self.present = True
        self.exported = False
        self.sock = None
        self.watch = None
        self.inbox = b''
        self.gatt = []           # exported GATT object paths, parents first
        self.chars = {}          # char uuid -> (path, flags, role)
        self.reject_writes = 0
        self.stats = {'relayed': 0, 'dropped': 0, 'writes': 0, 'subscribes': 0,
                      'connects': 0, 'rejected': 0}

    # -- the device object --

    def export(self):
        mock = STATE['mock']
        uuids = [s for s, _ in LAYOUTS[self.model]]
        mock.AddObject(self.path, DEVICE_IFACE, {
            'Address': dbus.String(self.address),
            'AddressType': dbus.String('random'),
            'Name': dbus.String(self.name),
            'Alias': dbus.String(self.name),
            'Adapter': dbus.ObjectPath(ADAPTER_PATH),
            'Paired': dbus.Boolean(False),
            'Bonded': dbus.Boolean(False),
            'Trusted': dbus.Boolean(False),
            'Blocked': dbus.Boolean(False),
            'LegacyPairing': dbus.Boolean(False),
            'Connected': dbus.Boolean(False),
            'ServicesResolved': dbus.Boolean(False),
            'RSSI': dbus.Int16(-60),
            'UUIDs': dbus.Array(uuids, signature='s'),
        }, [
            ('Connect', '', '', lambda obj: self.connect()),
            ('Disconnect', '', '', lambda obj: self.disconnect('the host asked')),
            ('Pair', '', '', lambda obj: None),
        ])
        mock.object_manager_emit_added(self.path)
        self.exported = True
        log(f'{self.name} ({self.model}) appears at {self.path}')

    def unexport(self):
        if not self.exported:
            return
        self.disconnect('out of range')
        mock = STATE['mock']
        mock.object_manager_emit_removed(self.path)
        mock.RemoveObject(self.path)
        self.exported = False
        log(f'{self.name} removed')

    def obj(self):
        return mockobject.objects[self.path]

    # -- the link --

    def connect(self):
        if not self.present or not self.exported:
            raise failed('le-connection-abort-by-local')
        if self.sock is not None:
            return  # already connected: BlueZ answers at once
        try:
            s = socket.create_connection(self.sim, timeout=5)
        except OSError as e:
            raise failed(f'le-connection-abort-by-local (the simulator at '
                         f'{self.sim[0]}:{self.sim[1]}: {e})')
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.setblocking(False)
        self.sock = s
        self.inbox = b''
        self.watch = GLib.io_add_watch(s.fileno(), GLib.PRIORITY_DEFAULT,
                                       GLib.IO_IN | GLib.IO_HUP | GLib.IO_ERR,
                                       self.on_sim)
        self.export_gatt()
        self.stats['connects'] += 1
        self.obj().UpdateProperties(DEVICE_IFACE, {'Connected': dbus.Boolean(True)})
        self.obj().UpdateProperties(DEVICE_IFACE, {'ServicesResolved': dbus.Boolean(True)})
        log(f'{self.name} connected to the simulator at {self.sim[0]}:{self.sim[1]}')

    def disconnect(self, why):
        if self.sock is None:
            return
        if self.watch is not None:
            GLib.source_remove(self.watch)
            self.watch = None
        try:
            self.sock.close()
        except OSError:
            pass
        self.sock = None
        self.unexport_gatt()
        if self.exported:
            self.obj().UpdateProperties(DEVICE_IFACE, {
                'ServicesResolved': dbus.Boolean(False)})
            self.obj().UpdateProperties(DEVICE_IFACE, {'Connected': dbus.Boolean(False)})
        log(f'{self.name} disconnected: {why}')

    def export_gatt(self):
        mock = STATE['mock']
        handle = 0x000c
        for service_uuid, chars in LAYOUTS[self.model]:
            spath = f'{self.path}/service{handle:04x}'
            handle += 1
            mock.AddObject(spath, SERVICE_IFACE, {
                'UUID': dbus.String(service_uuid),
                'Primary': dbus.Boolean(True),
                'Device': dbus.ObjectPath(self.path),
                'Includes': dbus.Array([], signature='o'),
            }, [])
            mock.object_manager_emit_added(spath)
            self.gatt.append(spath)
            for char_uuid, flags, role in chars:
                cpath = f'{spath}/char{handle:04x}'
                handle += 2
                mock.AddObject(cpath, CHAR_IFACE, {
                    'UUID': dbus.String(char_uuid),
                    'Service': dbus.ObjectPath(spath),
                    'Flags': dbus.Array(flags, signature='s'),
                    'Value': dbus.Array([], signature='y'),
                    'Notifying': dbus.Boolean(False),
                    'MTU': dbus.UInt16(247),
                }, self.char_methods(char_uuid))
                mock.object_manager_emit_added(cpath)
                self.gatt.append(cpath)
                self.chars[char_uuid] = (cpath, flags, role)

    def unexport_gatt(self):
        mock = STATE['mock']
        for path in reversed(self.gatt):
            mock.object_manager_emit_removed(path)
            mock.RemoveObject(path)
        self.gatt = []
        self.chars = {}

    def char_methods(self, uuid):
        return [
            ('StartNotify', '', '', lambda obj: self.start_notify(uuid)),
            ('StopNotify', '', '', lambda obj: self.stop_notify(uuid)),
            ('WriteValue', 'aya{sv}', '', lambda obj, v, o: self.write_value(uuid, v, o)),
            ('ReadValue', 'a{sv}', 'ay', lambda obj, o: self.read_value(uuid)),
        ]

    def char_obj(self, uuid):
        return mockobject.objects[self.chars[uuid][0]]

    def start_notify(self, uuid):
        _, flags, _ = self.chars[uuid]
        if 'notify' not in flags and 'indicate' not in flags:
            raise failed('Operation is not supported', 'org.bluez.Error.NotSupported')
        obj = self.char_obj(uuid)
        if obj.props[CHAR_IFACE]['Notifying']:
            return
        obj.UpdateProperties(CHAR_IFACE, {'Notifying': dbus.Boolean(True)})
        self.stats['subscribes'] += 1
        self.send(b'\x00S' + uuid.encode())

    def stop_notify(self, uuid):
        obj = self.char_obj(uuid)
        if obj.props[CHAR_IFACE]['Notifying']:
            obj.UpdateProperties(CHAR_IFACE, {'Notifying': dbus.Boolean(False)})

    def write_value(self, uuid, value, options):
        _, flags, role = self.chars[uuid]
        kind = str(options.get('type', 'request'))
        wanted = 'write-without-response' if kind == 'command' else 'write'
        if wanted not in flags:
            raise failed(f'Write not permitted ({kind} on {uuid})',
                         'org.bluez.Error.NotPermitted')
        if self.reject_writes > 0:
            self.reject_writes -= 1
            self.stats['rejected'] += 1
            raise failed('Operation failed with ATT error: 0x0e (unlikely error)')
        data = bytes(value)
        self.stats['writes'] += 1
        self.send(data if role == 'command' else b'\x00W' + uuid.encode() + data)

    def read_value(self, uuid):
        _, flags, _ = self.chars[uuid]
        if 'read' not in flags:
            raise failed('Read not permitted', 'org.bluez.Error.NotPermitted')
        if uuid.startswith(SAP6) and uuid.endswith('6'):
            return dbus.Array(b'SAP6', signature='y')
        return self.char_obj(uuid).props[CHAR_IFACE]['Value']

    def send(self, msg):
        if self.sock is None:
            raise failed('Not connected', 'org.bluez.Error.NotConnected')
        if len(msg) > 255:
            raise failed(f'a write of {len(msg)} bytes: the framing to the simulator takes 255',
                         'org.bluez.Error.InvalidValueLength')
        self.sock.setblocking(True)
        try:
            self.sock.sendall(bytes([len(msg)]) + msg)
        except OSError as e:
            self.disconnect(f'the simulator went away ({e})')
            raise failed('Not connected', 'org.bluez.Error.NotConnected')
        finally:
            if self.sock is not None:
                self.sock.setblocking(False)

    def on_sim(self, _fd, _cond):
        try:
            data = self.sock.recv(65536)
        except BlockingIOError:
            return True
        except OSError as e:
            data = b''
            log(f'{self.name}: {e}')
        if not data:
            # The simulator closed the link: the radio link is lost.
            self.watch = None
            self.disconnect('the simulator closed the link')
            return False
        self.inbox += data
        while self.inbox and len(self.inbox) > self.inbox[0]:
            n = self.inbox[0]
            msg, self.inbox = self.inbox[1:1 + n], self.inbox[1 + n:]
            self.notify(msg)
        return True

    def notify(self, msg):
        for uuid, (_, _, role) in self.chars.items():
            if role == 'notify':
                value = msg
                break
            if isinstance(role, int) and msg[:1] == bytes([role]):
                value = msg[1:]
                break
        else:
            self.stats['dropped'] += 1
            log(f'{self.name}: a message for no characteristic: {msg.hex()}')
            return
        obj = self.char_obj(uuid)
        if not obj.props[CHAR_IFACE]['Notifying']:
            self.stats['dropped'] += 1
            return
        self.stats['relayed'] += 1
        obj.UpdateProperties(CHAR_IFACE, {'Value': dbus.Array(value, signature='y')})


def device(name):
    try:
        return DEVICES[str(name)]
    except KeyError:
        raise failed(f'no simulated device named {name}', 'org.bluez.Error.DoesNotExist')


# -- org.bluez.Adapter1 --

def start_discovery(_obj):
    if not STATE['discovering']:
        STATE['discovering'] = True
        adapter().UpdateProperties(ADAPTER_IFACE, {'Discovering': dbus.Boolean(True)})
    for d in DEVICES.values():
        if d.present and not d.exported:
            d.export()


def stop_discovery(_obj):
    if not STATE['discovering']:
        raise failed('No discovery started', 'org.bluez.Error.Failed')
    STATE['discovering'] = False
    adapter().UpdateProperties(ADAPTER_IFACE, {'Discovering': dbus.Boolean(False)})


def remove_device(_obj, path):
    for d in DEVICES.values():
        if d.path == str(path) and d.exported:
            d.unexport()
            return
    raise failed(f'no device {path}', 'org.bluez.Error.DoesNotExist')


def adapter():
    return mockobject.objects[ADAPTER_PATH]


# -- the tests' controls --

@dbus.service.method(CONTROL_IFACE, in_signature='s', out_signature='')
def Vanish(self, name):
    d = device(name)
    d.present = False
    d.unexport()


@dbus.service.method(CONTROL_IFACE, in_signature='s', out_signature='')
def Return(self, name):
    d = device(name)
    d.present = True
    if STATE['discovering'] and not d.exported:
        d.export()


@dbus.service.method(CONTROL_IFACE, in_signature='su', out_signature='')
def RejectWrites(self, name, count):
    device(name).reject_writes = int(count)


@dbus.service.method(CONTROL_IFACE, in_signature='s', out_signature='a{su}')
def Stats(self, name):
    return dbus.Dictionary(device(name).stats, signature='su')


_mock_introspect = mockobject.DBusMockObject.Introspect


@dbus.service.method(dbus.INTROSPECTABLE_IFACE, in_signature='', out_signature='s',
                     path_keyword='object_path', connection_keyword='connection')
def _introspect(self, object_path, connection):
    '''dbusmock's introspection with the child nodes last, as BlueZ's own
    (libdbus) gives them: dbusmock appends an interface that has properties
    and no methods (GattService1) after the nodes, and bluez-async's XML
    reader takes a second run of <interface> for a duplicate field.'''
    tree = ElementTree.fromstring(_mock_introspect(self, object_path, connection))
    nodes = [e for e in tree if e.tag == 'node']
    for n in nodes:
        tree.remove(n)
        tree.append(n)
    return ElementTree.tostring(tree, encoding='unicode')


mockobject.DBusMockObject.Introspect = _introspect


def load(mock, parameters):
    STATE['mock'] = mock
    mock.AddObject(ADAPTER_PATH, ADAPTER_IFACE, {
        'Address': dbus.String('00:1A:7D:DA:71:13'),
        'AddressType': dbus.String('public'),
        'Name': dbus.String('hedgehog-standin'),
        'Alias': dbus.String('hedgehog-standin'),
        'Class': dbus.UInt32(0x000000),
        'Modalias': dbus.String('usb:v1D6Bp0246d0542'),
        'Powered': dbus.Boolean(True),
        'Discoverable': dbus.Boolean(False),
        'Pairable': dbus.Boolean(False),
        'Discovering': dbus.Boolean(False),
        'UUIDs': dbus.Array([], signature='s'),
    }, [
        ('StartDiscovery', '', '', start_discovery),
        ('StopDiscovery', '', '', stop_discovery),
        ('SetDiscoveryFilter', 'a{sv}', '', lambda obj, f: None),
        ('GetDiscoveryFilters', '', 'as',
         lambda obj: dbus.Array(['UUIDs', 'RSSI', 'Pathloss', 'Transport',
                                 'DuplicateData', 'Discoverable', 'Pattern'], signature='s')),
        ('RemoveDevice', 'o', '', remove_device),
    ])
    mock.object_manager_emit_added(ADAPTER_PATH)
    for spec in parameters.get('devices', []):
        d = Device(spec)
        if d.name in DEVICES:
            raise ValueError(f'device {d.name} given twice')
        DEVICES[d.name] = d
    log(f'ready: adapter {ADAPTER_PATH}, devices ' +
        ', '.join(f'{d.name} ({d.model}) -> {d.sim[0]}:{d.sim[1]}' for d in DEVICES.values()))
